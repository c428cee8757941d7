//! Non-negative numbers of unbounded range: `m · 2^(256 e)`.
//!
//! The backward pass works with `E = exp(V)` rather than with `V` itself, because a sum
//! of exponentials then costs one multiply-add per successor instead of one `exp` per
//! successor. Plain `f64` cannot hold `exp(V)`: soft values of one problem span thousands
//! of nats (the reference grid spans 3 000), far beyond the ±709 of a double. [`Ext`]
//! keeps the exponent in an integer *band* `e` of 256 binary orders each and the mantissa
//! `m ∈ [1, 2^256)` in a double, so that `ln Ext = ln m + 256 e ln 2` is the log-space value
//! split into an integer and a fractional part. Rescaling between bands multiplies by exact
//! powers of two, so the arithmetic is as accurate as plain double arithmetic on `E`
//! (relative `1e-16` on `E` is `1e-16` absolute on `V`, where a double holding `V ≈ 1000`
//! is good to `1e-13`), and no value can overflow or underflow.

/// `256 ln 2`: nats per band.
pub(crate) const BAND_NATS: f64 = 256.0 * std::f64::consts::LN_2;
/// The band of zero: far below any band a finite value reaches, so that a zero term
/// aligned to any reference band is flushed, never turned into NaN.
pub(crate) const ZERO_BAND: i32 = -(1 << 28);

/// `2^(256 d)` for `d = -3..=2` at indices `1..=6`; index 0 (`d ≤ -4`) flushes to zero and
/// index 7 (`d ≥ 3`) is NaN, which makes the fast paths of the kernels fall back to their
/// exact slow path.
const FACTORS: [f64; 8] = [
    0.0,
    f64::from_bits(((1023 - 768) as u64) << 52),
    f64::from_bits(((1023 - 512) as u64) << 52),
    f64::from_bits(((1023 - 256) as u64) << 52),
    1.0,
    f64::from_bits(((1023 + 256) as u64) << 52),
    f64::from_bits(((1023 + 512) as u64) << 52),
    f64::NAN,
];

/// `2^(256 d)` for a band difference `d`: exact for `-3 ≤ d ≤ 2`, zero below (a term more
/// than 768 binary orders below its reference is dropped), NaN above.
#[inline(always)]
pub(crate) fn band_factor(d: i32) -> f64 {
    FACTORS[(d + 4).clamp(0, 7) as usize]
}

/// `2^(128 j)` for `j ∈ [-7, 7]`, exact.
#[inline(always)]
fn pow2_128(j: i32) -> f64 {
    f64::from_bits(((1023 + 128 * j) as u64) << 52)
}

/// A non-negative number `m · 2^(256 e)` with `m ∈ [1, 2^256)`, or zero (`m = 0`,
/// `e = ZERO_BAND`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ext {
    /// Mantissa, in `[1, 2^256)` (or 0).
    pub(crate) m: f64,
    /// Band.
    pub(crate) e: i32,
}

impl Ext {
    /// Zero.
    pub(crate) const ZERO: Ext = Ext { m: 0.0, e: ZERO_BAND };
    /// One.
    pub(crate) const ONE: Ext = Ext { m: 1.0, e: 0 };

    /// `m · 2^(256 e)` brought into normal form. `m` must be finite and `>= 0`; a
    /// subnormal `m` counts as zero.
    #[inline(always)]
    pub(crate) fn normalize(m: f64, e: i32) -> Ext {
        let biased = ((m.to_bits() >> 52) & 0x7ff) as i32;
        if biased == 0 {
            return Ext::ZERO;
        }
        let j = (biased - 1023) >> 8; // floor((exponent) / 256), in [-4, 3]
        let s = pow2_128(-j);
        Ext { m: m * s * s, e: e + j }
    }

    /// A double `x >= 0` (finite).
    #[inline]
    pub(crate) fn from_f64(x: f64) -> Ext {
        Ext::normalize(x, 0)
    }

    /// `exp(v)` for a log-space value `v` (`-∞` gives zero).
    pub(crate) fn from_ln(v: f64) -> Ext {
        if v == f64::NEG_INFINITY {
            return Ext::ZERO;
        }
        let band = (v / BAND_NATS).floor();
        let rest = v - band * BAND_NATS;
        Ext::normalize(rest.exp(), band as i32)
    }

    /// `ln` of the value (`-∞` for zero).
    #[inline]
    pub(crate) fn ln(self) -> f64 {
        if self.m == 0.0 {
            f64::NEG_INFINITY
        } else {
            self.m.ln() + f64::from(self.e) * BAND_NATS
        }
    }

    /// Whether the value is zero.
    #[inline(always)]
    pub(crate) fn is_zero(self) -> bool {
        self.m == 0.0
    }

    /// The product.
    #[inline(always)]
    pub(crate) fn mul(self, o: Ext) -> Ext {
        if self.m == 0.0 || o.m == 0.0 {
            return Ext::ZERO;
        }
        Ext::normalize(self.m * o.m, self.e + o.e)
    }

    /// The quotient `self / o` (`o` non-zero).
    #[inline]
    pub(crate) fn div(self, o: Ext) -> Ext {
        if self.m == 0.0 {
            return Ext::ZERO;
        }
        Ext::normalize(self.m / o.m, self.e - o.e)
    }

    /// The sum, exact to rounding (a term more than 768 binary orders below the other is
    /// dropped).
    #[inline]
    pub(crate) fn add(self, o: Ext) -> Ext {
        let (hi, lo) = if self.e >= o.e { (self, o) } else { (o, self) };
        if hi.m == 0.0 {
            return Ext::ZERO;
        }
        Ext::normalize(hi.m + lo.m * band_factor(lo.e - hi.e), hi.e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn normal_form_round_trips_through_logs() {
        for v in [
            -5000.0, -709.5, -177.5, -1.0, 0.0, 1e-300, 0.5, 177.0, 177.5, 710.0, 12345.6,
        ] {
            let x = Ext::from_ln(v);
            assert!(x.m >= 1.0 && x.m < 2f64.powi(256), "{v}: {x:?}");
            assert!(close(x.ln(), v, 1e-15), "{v} -> {}", x.ln());
        }
        assert!(Ext::from_ln(f64::NEG_INFINITY).is_zero());
        assert_eq!(Ext::ZERO.ln(), f64::NEG_INFINITY);
    }

    #[test]
    fn arithmetic_matches_log_space() {
        let (a, b) = (Ext::from_ln(-900.25), Ext::from_ln(-1000.5));
        assert!(close(a.mul(b).ln(), -1900.75, 1e-15));
        assert!(close(a.div(b).ln(), 100.25, 1e-15));
        let sum = a.add(b).ln();
        let expect = -900.25 + (1.0 + (-100.25f64).exp()).ln();
        assert!(close(sum, expect, 1e-15));
        // a term 2000 nats below is dropped, as log-space addition would round it away
        assert_eq!(a.add(Ext::from_ln(-3000.0)), a);
        assert_eq!(a.add(Ext::ZERO), a);
        // reading a value out as a logarithm rounds to the precision of ln m (m < 2^256)
        assert!((Ext::from_f64(0.375).ln() - 0.375f64.ln()).abs() < 1e-13);
    }

    #[test]
    fn extremes_of_the_double_range_normalise() {
        for x in [
            f64::MIN_POSITIVE,
            1e-300,
            1.0,
            2f64.powi(255),
            2f64.powi(256),
            1e300,
            f64::MAX,
        ] {
            let e = Ext::from_f64(x);
            assert!(e.m >= 1.0 && e.m < 2f64.powi(256), "{x}: {e:?}");
            assert!(close(e.ln(), x.ln(), 1e-15));
        }
        assert!(Ext::from_f64(5e-324).is_zero(), "a subnormal counts as zero");
    }

    #[test]
    fn band_factors_are_exact_powers_of_two() {
        assert_eq!(band_factor(0), 1.0);
        assert_eq!(band_factor(-1), 2f64.powi(-256));
        assert_eq!(band_factor(-3), 2f64.powi(-768));
        assert_eq!(band_factor(2), 2f64.powi(512));
        assert_eq!(band_factor(-4), 0.0);
        assert_eq!(band_factor(ZERO_BAND), 0.0);
        assert!(band_factor(3).is_nan());
        assert!(band_factor(-ZERO_BAND).is_nan());
    }
}
