"""Mutation tests of the `hirl` binary on the repository's fixture files.

Usage: python3 xtask/python/fuzz_cli.py --hirl target/release/hirl [--cases N] [--seed S]
           [--only SUBSTRING] [--model HIERARCHY_RON] [--keep DIR]

Each case takes one input file of a subcommand (an MDP, a grid domain, a policy, an options
file, an IRL problem, a recording in Motive CSV or C3D, a scene, an H3 or hierarchy model),
mutates it once or twice (a number replaced by an out-of-range value, bytes overwritten, a
range cut out or copied elsewhere), runs the subcommand on it and checks what the command
line promises: exit status 0 with one JSON document ending in a newline on stdout, or exit
status 2 with one line starting `error: ` on stderr and nothing on stdout; never an
internal error (a panic), another status, or more than 60 s. `--model` (the `hierarchy.ron`
of `cargo xtask experiment hierarchy`) adds `hirl nav plan` on its H3 model and `hirl
hierarchy run` on the model itself. Cases that break the promise are listed and, with
`--keep`, copied there. Prints one summary line per target; exits 1 if any case broke it.
"""
import argparse
import pathlib
import random
import re
import shutil
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
FIX = ROOT / "fixtures"

SPECIAL = ["-1", "0", "-0", "1e308", "-1e308", "NaN", "inf", "1e-320", "99999999999",
           "18446744073709551616", "0.5", "2", "-2", "3", "1000000", '""', "[]", "null",
           "true", "4", "5", "6", "10", "100"]
NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def mutate(data, rng):
    data = bytearray(data)
    k = rng.randrange(6)
    if k <= 2:
        found = list(NUMBER.finditer(bytes(data)))
        if found:
            m = rng.choice(found)
            return bytes(data[:m.start()] + rng.choice(SPECIAL).encode() + data[m.end():])
    if k == 3 and len(data) > 2:
        a = rng.randrange(len(data))
        return bytes(data[:a] + data[min(len(data), a + rng.randrange(1, 50)):])
    if k == 4 and len(data) > 2:
        a = rng.randrange(len(data))
        b = min(len(data), a + rng.randrange(1, 80))
        c = rng.randrange(len(data))
        return bytes(data[:c] + data[a:b] + data[c:])
    for _ in range(rng.randrange(1, 4)):
        if data:
            data[rng.randrange(len(data))] = rng.randrange(256)
    return bytes(data)


def nav_model_of(hierarchy_ron):
    """The H3 model embedded in a hierarchy model file, as a file of its own."""
    text = hierarchy_ron.read_text()
    i = text.index("h3: (") + len("h3: ")
    depth = 0
    for j in range(i, len(text)):
        depth += {"(": 1, ")": -1}.get(text[j], 0)
        if depth == 0:
            return text[i:j + 1] + "\n"
    raise ValueError(f"{hierarchy_ron}: no h3 section")


def targets(work, hirl, model):
    """(name, input file, suffix, argv for a mutated copy at path p)."""
    policy = work / "policy4x4.json"
    policy.write_bytes(subprocess.run(
        [hirl, "solve", "--mdp", str(FIX / "envs/frozenlake4x4.json")],
        capture_output=True, check=True).stdout)
    lake, corridor = str(FIX / "envs/frozenlake4x4.json"), str(FIX / "mdps/corridor.ron")
    state = "2,2,2,2,1,1,1,1,1,1,2"
    out = [
        ("solve-json", FIX / "envs/frozenlake4x4.json", ".json", lambda p: ["solve", "--mdp", p]),
        ("solve-ron", FIX / "mdps/corridor.ron", ".ron", lambda p: ["solve", "--mdp", p]),
        ("solve-grid", FIX / "domains/two_rooms.ron", ".ron", lambda p: ["solve", "--mdp", p]),
        ("subgoals-grid", FIX / "domains/four_rooms.ron", ".ron",
         lambda p: ["subgoals", "--mdp", p, "--learn", "q-learning", "--episodes", "30", "--samples", "20"]),
        ("subgoals-policy", policy, ".json", lambda p: ["subgoals", "--mdp", lake, "--policy", p]),
        ("partition-options-json", FIX / "partition/corridor_options.json", ".json",
         lambda p: ["partition", "--mdp", corridor, "--options", p, "--epsilon", "0"]),
        ("partition-options-ron", FIX / "partition/corridor_options.ron", ".ron",
         lambda p: ["partition", "--mdp", corridor, "--options", p]),
        ("partition-mdp", FIX / "partition/ring.ron", ".ron",
         lambda p: ["partition", "--mdp", p, "--delta", "0.1", "--epsilon", "0.5"]),
        ("irl", FIX / "maxent/maxent_grid32.json", ".json", lambda p: ["irl", "--problem", p, "--iterations", "3"]),
        ("inspect-csv", FIX / "recordings/task1_short.csv", ".csv", lambda p: ["inspect", p]),
        ("inspect-c3d", FIX / "recordings/task1_short.c3d", ".c3d", lambda p: ["inspect", p]),
        ("inspect-c3d-int", FIX / "recordings/task1_short_int.c3d", ".c3d", lambda p: ["inspect", p]),
        ("inspect-scene", FIX / "scenes/lab.ron", ".ron",
         lambda p: ["inspect", str(FIX / "recordings/task1_short.csv"), "--scene", p]),
    ]
    if model is not None:
        nav = work / "nav.ron"
        nav.write_text(nav_model_of(model))
        out += [
            ("nav-plan", nav, ".ron", lambda p: ["nav", "plan", "--model", p, "--from", "1.5,0.5", "--to", "3.5,3.5"]),
            ("hierarchy-run", model, ".ron", lambda p: ["hierarchy", "run", "--model", p, "--state", state]),
        ]
    return out


def broken(rc, stdout, stderr):
    """What the run did against the promise, or None."""
    if rc == "timeout":
        return "no answer within 60 s"
    if "internal error" in stderr:
        return "internal error"
    if rc == 0:
        return None if stdout.endswith(b"\n") and stdout.count(b"\n") == 1 else "stdout is not one line"
    if rc == 2:
        lines = stderr.splitlines()
        if stdout or len(lines) != 1 or not lines[0].startswith("error: "):
            return "not one error line"
        return None
    return f"exit status {rc}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hirl", required=True)
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only")
    ap.add_argument("--model", type=pathlib.Path)
    ap.add_argument("--keep", type=pathlib.Path)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        work = pathlib.Path(tmp)
        for name, source, suffix, argv in targets(work, args.hirl, args.model):
            if args.only and args.only not in name:
                continue
            base = source.read_bytes()
            statuses, bad = {}, 0
            for i in range(args.cases):
                data = base
                for _ in range(rng.randrange(1, 3)):
                    data = mutate(data, rng)
                path = work / f"case{suffix}"
                path.write_bytes(data)
                try:
                    r = subprocess.run([args.hirl] + argv(str(path)), capture_output=True, timeout=60)
                    rc, out, err = r.returncode, r.stdout, r.stderr.decode(errors="replace")
                except subprocess.TimeoutExpired:
                    rc, out, err = "timeout", b"", ""
                statuses[rc] = statuses.get(rc, 0) + 1
                what = broken(rc, out, err)
                if what is not None:
                    bad += 1
                    print(f"{name} case {i}: {what}: {err.strip()[:200]}")
                    if args.keep is not None:
                        args.keep.mkdir(parents=True, exist_ok=True)
                        shutil.copy(path, args.keep / f"{name}-{i}{suffix}")
            failures += bad
            counts = ", ".join(f"status {k}: {v}" for k, v in sorted(statuses.items(), key=str))
            print(f"{name}: {args.cases} cases, {bad} broken ({counts})", flush=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
