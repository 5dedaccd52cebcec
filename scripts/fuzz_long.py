"""The long fuzz run of docs/reliability.md: tests/python/test_fuzz.py with many examples per
target, in a child process (a crash of the extension kills the child, not this script), under an
overall time limit (a hang is a run that does not finish in it, or a single call slower than
--hang-seconds). Prints the counts per target, the crashes, hangs and failures, the duration and
the machine, as a Markdown table.

Usage: .venv/bin/python scripts/fuzz_long.py [--examples N] [--seed S] [--timeout SECONDS]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def machine() -> str:
    model = platform.processor() or "unknown processor"
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores ({model}), Python {platform.python_version()}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=25000, help="examples per target")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed")
    parser.add_argument("--timeout", type=float, default=3 * 3600.0, help="limit of the whole run, s")
    parser.add_argument("--hang-seconds", type=float, default=10.0,
                        help="a single call slower than this counts as a hang")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory() as tmp:
        report = pathlib.Path(tmp) / "fuzz.json"
        env = dict(os.environ, NAPOSE_FUZZ_EXAMPLES=str(args.examples),
                   NAPOSE_FUZZ_SEED=str(args.seed), NAPOSE_FUZZ_REPORT=str(report))
        command = [sys.executable, "-m", "pytest", "tests/python/test_fuzz.py", "-q", "-k",
                   "test_fuzz", "-p", "no:cacheprovider"]
        start = time.perf_counter()
        timed_out = False
        try:
            child = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True,
                                   timeout=args.timeout)
            returncode, output = child.returncode, child.stdout + child.stderr
        except subprocess.TimeoutExpired as error:
            timed_out = True
            returncode = None
            partial = error.stdout or b""
            output = partial.decode(errors="replace") if isinstance(partial, bytes) else partial
        duration = time.perf_counter() - start
        stats = json.loads(report.read_text()) if report.exists() else {}

    crashed = returncode is not None and returncode < 0  # killed by a signal (segfault, abort)
    slow = {name: s["max_call_seconds"] for name, s in stats.items()
            if s["max_call_seconds"] > args.hang_seconds}
    total = sum(int(s["calls"]) for s in stats.values())
    print(f"command: NAPOSE_FUZZ_EXAMPLES={args.examples} NAPOSE_FUZZ_SEED={args.seed} "
          f"{' '.join(command[2:])}")
    print(f"machine: {machine()}")
    print(f"duration: {duration:.0f} s; calls: {total}; crashes: {int(crashed)}; "
          f"hangs: {int(timed_out) + len(slow)}; pytest exit status: {returncode}\n")
    print("| target | calls | returned | success | ValueError | TypeError | slowest call (s) |")
    print("|---|---|---|---|---|---|---|")
    for name, s in stats.items():
        print(f"| {name} | {s['calls']} | {s['returned']} | {s['success']} | {s['value_error']} | "
              f"{s['type_error']} | {s['max_call_seconds']:.3g} |")
    if returncode != 0:
        print("\nthe run did not pass; its output ends with:\n")
        print("\n".join(output.strip().splitlines()[-60:]))
    return 0 if returncode == 0 and not slow and total > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
