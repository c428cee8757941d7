//! Sums over the links of a lattice in stencil form.
//!
//! On a grid the links of almost every node lead a fixed offset away (`±1`, `±N`,
//! `±N ± 1` and `0` for moves that stay), so a sum `Σ_e w_e x(s'_e)` over the links of node
//! `s` is `Σ_o W_o(s) x(s + o)` over a handful of offsets `o`. With one weight array per
//! offset the sums of a run of nodes read every array in order, without gathers: loops the
//! compiler vectorises. Links that fit no common offset (the sink's, a goal's, a wrap-around
//! of an irregular graph) are kept aside and added after the stencil's terms.
//!
//! The order of the terms of each node's sum (offsets in increasing order, then the links
//! kept aside in link order) depends neither on the run of nodes nor on the thread count.

use crate::kernel::extended::Link;

/// An offset must serve at least one node in this many to be part of a stencil.
const MIN_SHARE: usize = 8;
/// At most this many offsets.
const MAX_OFFSETS: usize = 16;
/// The stencil must cover at least this share (in tenths) of the links.
const MIN_COVER_TENTHS: usize = 9;
/// Offsets summed in one pass over a run of nodes.
const GROUP: usize = 5;
/// Marks a link kept aside.
const ASIDE: u8 = u8::MAX;

/// Where each link of a CSR link list sits in a stencil: its offset's index, or [`ASIDE`].
/// Depends on the graph only; the weights are filled in per weight vector
/// ([`Stencil::new`]).
#[derive(Debug, Clone)]
pub(crate) struct Shape {
    offsets: Vec<isize>,
    slot: Vec<u8>,
}

impl Shape {
    /// The stencil shape of the links `nodes[starts[s]..starts[s + 1]]` of every node `s`,
    /// or `None` when a few common offsets do not cover nearly all the links.
    pub(crate) fn new(starts: &[u32], nodes: &[u32]) -> Option<Self> {
        let n = starts.len().checked_sub(1)?;
        if n == 0 {
            return None;
        }
        let offset = |s: usize, j: usize| nodes[j] as isize - s as isize;
        let mut count: std::collections::BTreeMap<isize, usize> = std::collections::BTreeMap::new();
        for s in 0..n {
            for j in starts[s] as usize..starts[s + 1] as usize {
                *count.entry(offset(s, j)).or_default() += 1;
            }
        }
        let mut common: Vec<(isize, usize)> = count.into_iter().filter(|&(_, c)| c * MIN_SHARE >= n).collect();
        // the most used offsets, ties to the smaller offset; then in increasing order
        common.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        common.truncate(MAX_OFFSETS);
        let mut offsets: Vec<isize> = common.iter().map(|&(o, _)| o).collect();
        offsets.sort_unstable();
        let mut slot = vec![ASIDE; nodes.len()];
        let mut covered = 0;
        for s in 0..n {
            let mut used = 0u32;
            for j in starts[s] as usize..starts[s + 1] as usize {
                if let Ok(i) = offsets.binary_search(&offset(s, j)) {
                    // a second link with the same offset (a repeated successor) goes aside
                    if used & (1 << i) == 0 {
                        used |= 1 << i;
                        slot[j] = i as u8;
                        covered += 1;
                    }
                }
            }
        }
        (!offsets.is_empty() && covered * 10 >= nodes.len() * MIN_COVER_TENTHS).then_some(Self { offsets, slot })
    }
}

/// The links of every node in stencil form for one weight vector.
#[derive(Debug, Clone)]
pub(crate) struct Stencil {
    n: usize,
    offsets: Vec<isize>,
    /// `W_o(s)` at `o_index · n + s` (0 where node `s` has no link at offset `o`).
    weights: Vec<f64>,
    /// `(node, link)` of the links kept aside, by node.
    aside: Vec<(u32, Link)>,
}

impl Stencil {
    /// The stencil of CSR links `links` (node ranges `starts`) laid out by `shape`. Links of
    /// weight 0 are left out.
    pub(crate) fn new(shape: &Shape, starts: &[u32], links: &[Link]) -> Self {
        let n = starts.len() - 1;
        let mut weights = vec![0.0; shape.offsets.len() * n];
        let mut aside = Vec::new();
        for s in 0..n {
            for j in starts[s] as usize..starts[s + 1] as usize {
                let link = links[j];
                if link.w == 0.0 {
                    continue;
                }
                match shape.slot[j] {
                    ASIDE => aside.push((s as u32, link)),
                    i => weights[i as usize * n + s] = link.w,
                }
            }
        }
        Self {
            n,
            offsets: shape.offsets.clone(),
            weights,
            aside,
        }
    }

    /// `out[i] = Σ_e w_e xs[s'_e]` for the nodes `s = base + i`. Every entry of `xs` must be
    /// finite (a zero weight times it must be zero) and `xs` must hold every linked node.
    #[inline]
    pub(crate) fn sum(&self, base: usize, out: &mut [f64], xs: &[f64]) {
        let len = out.len();
        debug_assert!(base + len <= self.n);
        let (b, m) = (base as isize, xs.len() as isize);
        // the nodes `i` for which every `s + o` lies in `xs`
        let lo = self
            .offsets
            .iter()
            .map(|&o| (-(b + o)).clamp(0, len as isize))
            .max()
            .unwrap_or(0) as usize;
        let hi = self
            .offsets
            .iter()
            .map(|&o| (m - b - o).clamp(0, len as isize))
            .min()
            .unwrap_or(0) as usize;
        if len > 0 && lo == 0 && hi == len {
            self.fused(base, out, xs);
        } else {
            self.by_offset(base, out, xs);
        }
        let first = self.aside.partition_point(|&(s, _)| (s as usize) < base);
        for &(s, link) in &self.aside[first..] {
            let i = s as usize - base;
            if i >= len {
                break;
            }
            out[i] += link.w * xs[link.node as usize];
        }
    }

    /// The stencil terms of a run of nodes all of whose linked nodes lie in `xs`: the
    /// offsets in groups of at most [`GROUP`], one pass over the run per group (few enough
    /// streams to stay in registers), the terms of each node added in offset order.
    #[inline(always)]
    fn fused(&self, base: usize, out: &mut [f64], xs: &[f64]) {
        let k = self.offsets.len();
        let mut from = 0;
        while from < k {
            let to = (from + GROUP).min(k);
            macro_rules! group {
                ($g:literal) => {
                    self.group::<$g>(from, base, out, xs)
                };
            }
            match to - from {
                1 => group!(1),
                2 => group!(2),
                3 => group!(3),
                4 => group!(4),
                _ => group!(5),
            }
            from = to;
        }
    }

    /// Adds the terms of offsets `from..from + G` to `out` (sets it for `from = 0`).
    #[inline(always)]
    fn group<const G: usize>(&self, from: usize, base: usize, out: &mut [f64], xs: &[f64]) {
        let len = out.len();
        let w: [&[f64]; G] = std::array::from_fn(|j| {
            let at = (from + j) * self.n + base;
            &self.weights[at..at + len]
        });
        let x: [&[f64]; G] = std::array::from_fn(|j| {
            let at = (base as isize + self.offsets[from + j]) as usize;
            &xs[at..at + len]
        });
        let first = from == 0;
        for (i, a) in out.iter_mut().enumerate() {
            let mut acc = if first { 0.0 } else { *a };
            for j in 0..G {
                acc += w[j][i] * x[j][i];
            }
            *a = acc;
        }
    }

    /// The stencil terms of a run of nodes, one offset after the other, each over the nodes
    /// whose `s + o` lies in `xs` (the others have weight 0 at `o`).
    fn by_offset(&self, base: usize, out: &mut [f64], xs: &[f64]) {
        let len = out.len();
        out.fill(0.0);
        let (b, m) = (base as isize, xs.len() as isize);
        for (i, &o) in self.offsets.iter().enumerate() {
            let w = &self.weights[i * self.n + base..i * self.n + base + len];
            let lo = (-(b + o)).clamp(0, len as isize) as usize;
            let hi = (m - b - o).clamp(0, len as isize) as usize;
            if lo >= hi {
                continue;
            }
            let from = (b + o + lo as isize) as usize;
            let xv = &xs[from..from + (hi - lo)];
            for ((a, &wi), &xi) in out[lo..hi].iter_mut().zip(&w[lo..hi]).zip(xv) {
                *a += wi * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 × 5 grid with 4-neighbour links (weights from the link index), the last node a
    /// sink linked from corner 0 and from node 13.
    fn grid() -> (Vec<u32>, Vec<Link>) {
        let (r, c) = (4usize, 5usize);
        let mut starts = vec![0u32];
        let mut links = Vec::new();
        for s in 0..r * c {
            let (i, j) = (s / c, s % c);
            let mut next = vec![s];
            if i > 0 {
                next.push(s - c);
            }
            if i + 1 < r {
                next.push(s + c);
            }
            if j > 0 {
                next.push(s - 1);
            }
            if j + 1 < c {
                next.push(s + 1);
            }
            if s == 0 || s == 13 {
                next.push(r * c);
            }
            for t in next {
                links.push(Link {
                    w: 1.0 + links.len() as f64 / 7.0,
                    node: t as u32,
                });
            }
            starts.push(links.len() as u32);
        }
        links.push(Link {
            w: 1.0,
            node: (r * c) as u32,
        });
        starts.push(links.len() as u32);
        (starts, links)
    }

    /// `Σ_e w_e xs[s'_e]` of every node, link by link in link order.
    fn link_sums(starts: &[u32], links: &[Link], xs: &[f64]) -> Vec<f64> {
        starts
            .windows(2)
            .map(|r| {
                links[r[0] as usize..r[1] as usize]
                    .iter()
                    .map(|l| l.w * xs[l.node as usize])
                    .sum()
            })
            .collect()
    }

    #[test]
    fn sums_equal_the_link_sums_for_every_run_of_nodes() {
        let (starts, links) = grid();
        let nodes: Vec<u32> = links.iter().map(|l| l.node).collect();
        let shape = Shape::new(&starts, &nodes).expect("a grid is a stencil");
        assert_eq!(shape.offsets, vec![-5, -1, 0, 1, 5]);
        let st = Stencil::new(&shape, &starts, &links);
        assert_eq!(st.aside.len(), 2, "the links to the sink");
        let n = starts.len() - 1;
        let xs: Vec<f64> = (0..n + 3).map(|i| 0.5 + (i as f64).sin().abs()).collect();
        let direct = link_sums(&starts, &links, &xs);
        for run in [1, 3, 7, n] {
            let mut got = vec![0.0; n];
            for (k, part) in got.chunks_mut(run).enumerate() {
                st.sum(k * run, part, &xs);
            }
            for s in 0..n {
                assert!((got[s] - direct[s]).abs() <= 1e-12 * direct[s], "node {s}, run {run}");
            }
        }
        // an empty run before links of negative offset reads nothing
        st.sum(0, &mut [], &xs);
    }

    #[test]
    fn stencils_of_one_to_six_offsets_sum_exactly_up_to_the_end_of_the_values() {
        // a chain of nodes, each linked to `s + o` for every offset `o` that stays on the
        // chain, in increasing offset order (the stencil's order, so the sums agree bit for
        // bit); the values hold exactly the nodes, so the runs at either end miss terms
        // that the nodes in the middle have. 1, 2, 3, 4 and 6 offsets take every group
        // size of the fused sum (6 = 5 + 1), and `[0, 1]` is one-sided.
        let n = 12usize;
        for offsets in [
            vec![0],
            vec![0, 1],
            vec![-1, 0, 1],
            vec![-1, 0, 1, 2],
            vec![-2, -1, 0, 1, 2, 3],
        ] {
            let mut starts = vec![0u32];
            let mut links = Vec::new();
            for s in 0..n as isize {
                for t in offsets.iter().map(|o| s + o).filter(|t| (0..n as isize).contains(t)) {
                    links.push(Link {
                        w: 1.0 + links.len() as f64 / 3.0,
                        node: t as u32,
                    });
                }
                starts.push(links.len() as u32);
            }
            let nodes: Vec<u32> = links.iter().map(|l| l.node).collect();
            let shape = Shape::new(&starts, &nodes).expect("a chain is a stencil");
            assert_eq!(shape.offsets, offsets);
            let st = Stencil::new(&shape, &starts, &links);
            assert!(st.aside.is_empty());
            let xs: Vec<f64> = (0..n).map(|i| 2.0 + (i as f64).sqrt()).collect();
            let direct = link_sums(&starts, &links, &xs);
            for run in [1, 5, n] {
                let mut got = vec![f64::NAN; n];
                for (k, part) in got.chunks_mut(run).enumerate() {
                    st.sum(k * run, part, &xs);
                }
                assert_eq!(got, direct, "offsets {offsets:?}, run {run}");
            }
            // an empty run at the end writes nothing
            st.sum(n, &mut [], &xs);
        }
    }

    #[test]
    fn scattered_links_are_not_a_stencil() {
        // every node links to a node far away by a different offset
        let n = 64u32;
        let starts: Vec<u32> = (0..=n).collect();
        let nodes: Vec<u32> = (0..n).map(|s| (s * s + 7) % n).collect();
        assert!(Shape::new(&starts, &nodes).is_none());
    }
}
