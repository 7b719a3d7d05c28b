"""Run every fuzz target for longer than CI does (fault matrix rows 14 and 15).

    python -m ultrafine.tools.fuzz --minutes 10 --out fuzz/

The targets are the hypothesis tests of the event file decoders, the wire decoder and
the graph loader (``FILES``). CI runs each derandomized with a small budget; this runs
them in rounds of ``--examples`` examples per test, each round with a new hypothesis
seed, until the time is up, and writes ``fuzz.json`` and ``fuzz.md``: rounds, examples
per target, and every failure (a crash other than the clear error) with its seed, so it
can be replayed with ``pytest FILE --hypothesis-seed=SEED``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FILES = {
    "event file decoders": "tests/drivers/eventfiles/test_fuzz_decoders.py",
    "wire decoder": "tests/runtime/test_wire_fuzz.py",
    "graph loader": "tests/runtime/loading/test_loader_fuzz.py",
}


def one_round(file: str, seed: int, examples: int) -> dict:
    """One pytest run of ``file`` with ``examples`` examples per test and ``seed``."""
    env = {**os.environ, "ULTRAFINE_FUZZ_EXAMPLES": str(examples)}
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", file,
         f"--hypothesis-seed={seed}"],
        cwd=REPO, env=env, capture_output=True, text=True,
    )  # fmt: skip
    tail = proc.stdout.strip().splitlines()[-1] if proc.stdout.strip() else ""
    passed = int(m.group(1)) if (m := re.search(r"(\d+) passed", tail)) else 0
    failed = int(m.group(1)) if (m := re.search(r"(\d+) failed", tail)) else 0
    out = {"seed": seed, "rc": proc.returncode, "passed": passed, "failed": failed}
    out["wall_s"] = time.monotonic() - t0
    if proc.returncode != 0:
        out["output"] = proc.stdout[-4000:]
    return out


def run(minutes: float, examples: int, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + minutes * 60
    rounds: dict[str, list[dict]] = {name: [] for name in FILES}
    seed = 0
    while time.monotonic() < deadline:
        seed += 1
        for name, file in FILES.items():
            rounds[name].append(one_round(file, seed, examples))
            print(f"fuzz: {name} seed {seed}: rc {rounds[name][-1]['rc']}", file=sys.stderr)
            if time.monotonic() >= deadline:
                break
    summary = {"minutes": minutes, "examples_per_test_per_round": examples, "targets": {}}
    for name, rs in rounds.items():
        summary["targets"][name] = {
            "file": FILES[name],
            "rounds": len(rs),
            "examples": len(rs) * examples,  # per property test of the file
            "wall_s": sum(r["wall_s"] for r in rs),
            "failures": [r for r in rs if r["rc"] != 0],
        }
    (out / "fuzz.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "fuzz.md").write_text(markdown(summary))
    return summary


def markdown(s: dict) -> str:
    lines = [
        f"# Fuzzing: {s['minutes']:g} minutes, {s['examples_per_test_per_round']} examples "
        "per property test per round, a new seed each round",
        "",
        "| target | file | rounds | examples per property test | wall s | failing rounds |",
        "|---|---|---|---|---|---|",
    ]
    for name, t in s["targets"].items():
        fails = ", ".join(f"seed {f['seed']}" for f in t["failures"]) or "0"
        lines.append(
            f"| {name} | `{t['file']}` | {t['rounds']} | {t['examples']} | "
            f"{t['wall_s']:.0f} | {fails} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ultrafine.tools.fuzz", description=__doc__)
    ap.add_argument("--minutes", type=float, default=10.0, help="time budget (all targets)")
    ap.add_argument("--examples", type=int, default=500, help="examples per test per round")
    ap.add_argument("--out", type=Path, required=True, help="folder for fuzz.json, fuzz.md")
    a = ap.parse_args(argv)
    if a.minutes <= 0 or a.examples < 1:
        ap.error("--minutes must be > 0 and --examples >= 1")
    s = run(a.minutes, a.examples, a.out)
    print((a.out / "fuzz.md").read_text())
    return 1 if any(t["failures"] for t in s["targets"].values()) else 0


if __name__ == "__main__":
    sys.exit(main())
