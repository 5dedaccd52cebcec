"""The long fuzz run of docs/reliability.md: each target of tests/python/test_fuzz.py with many
examples, each in a child process (a crash of the extension kills the child, not this script),
--jobs of them at a time, under an overall time limit (a hang is a target that does not finish in
it, or a single call slower than --hang-seconds). Prints the counts per target, the crashes, hangs
and failures, the duration and the machine, as a Markdown table.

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
sys.path.insert(0, str(ROOT / "tests" / "python"))
from test_fuzz import TARGETS as _FUZZ_TARGETS  # noqa: E402  (the suite's own table)

TARGETS = tuple(target.name for target in _FUZZ_TARGETS)


def machine() -> str:
    model = platform.processor() or "unknown processor"
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores ({model}), "
        f"Python {platform.python_version()}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=20000, help="examples per target")
    parser.add_argument("--seed", type=int, default=0, help="hypothesis seed")
    parser.add_argument("--jobs", type=int, default=2, help="targets fuzzed at the same time")
    parser.add_argument(
        "--timeout", type=float, default=3 * 3600.0, help="limit of the whole run, s"
    )
    parser.add_argument(
        "--hang-seconds",
        type=float,
        default=10.0,
        help="a single call slower than this counts as a hang",
    )
    args = parser.parse_args()

    start = time.perf_counter()
    stats: dict[str, dict] = {}
    outcome: dict[str, str] = {}
    outputs: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        pending = list(TARGETS)
        running: dict[str, tuple[subprocess.Popen, pathlib.Path, object]] = {}
        while pending or running:
            while pending and len(running) < args.jobs:
                name = pending.pop(0)
                report = pathlib.Path(tmp) / f"{name}.json"
                log = open(pathlib.Path(tmp) / f"{name}.log", "w+")
                env = dict(
                    os.environ,
                    NAPOSE_FUZZ_EXAMPLES=str(args.examples),
                    NAPOSE_FUZZ_SEED=str(args.seed),
                    NAPOSE_FUZZ_REPORT=str(report),
                )
                command = [
                    sys.executable,
                    "-m",
                    "pytest",
                    f"tests/python/test_fuzz.py::test_fuzz[{name}]",
                    "-q",
                    "-p",
                    "no:cacheprovider",
                ]
                running[name] = (
                    subprocess.Popen(
                        command, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT
                    ),
                    report,
                    log,
                )
            time.sleep(1.0)
            over = time.perf_counter() - start > args.timeout
            for name, (child, report, log) in list(running.items()):
                if child.poll() is None and not over:
                    continue
                if child.poll() is None:
                    child.kill()
                    child.wait()
                    outcome[name] = "hang (time limit)"
                elif child.returncode < 0:
                    outcome[name] = f"crash (signal {-child.returncode})"
                else:
                    outcome[name] = "passed" if child.returncode == 0 else "failed"
                log.seek(0)
                outputs[name] = log.read()
                log.close()
                if report.exists():
                    stats[name] = json.loads(report.read_text())[name]
                del running[name]
            if over:
                for name in pending:
                    outcome[name] = "not run (time limit)"
                pending = []
    duration = time.perf_counter() - start

    slow = [name for name, s in stats.items() if s["max_call_seconds"] > args.hang_seconds]
    crashes = sum(o.startswith("crash") for o in outcome.values())
    hangs = sum(o.startswith("hang") for o in outcome.values()) + len(slow)
    total = sum(int(s["calls"]) for s in stats.values())
    print(
        f"command: scripts/fuzz_long.py --examples {args.examples} --seed {args.seed} "
        f"--jobs {args.jobs}"
    )
    print(f"machine: {machine()}")
    print(
        f"duration: {duration:.0f} s; calls: {total}; crashes: {crashes}; hangs: {hangs}; "
        f"failed: {sum(o == 'failed' for o in outcome.values())}\n"
    )
    print("| target | outcome | calls | returned | success | ValueError | slowest call (s) |")
    print("|---|---|---|---|---|---|---|")
    for name in TARGETS:
        s = stats.get(name)
        if s is None:
            print(f"| {name} | {outcome.get(name, '?')} | | | | | |")
            continue
        print(
            f"| {name} | {outcome[name]} | {s['calls']} | {s['returned']} | {s['success']} | "
            f"{s['value_error']} | {s['max_call_seconds']:.3g} |"
        )
    for name, o in outcome.items():
        if o != "passed":
            print(f"\n{name}: {o}; its output ends with:\n")
            print("\n".join(outputs.get(name, "").strip().splitlines()[-40:]))
    ok = all(o == "passed" for o in outcome.values()) and not slow and total > 0
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
