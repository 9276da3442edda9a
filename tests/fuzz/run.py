"""``make fuzz N=5000``: run N seeded fuzz cases of every command and print a summary table.

Usage: python tests/fuzz/run.py [--cases N] [--seed S] [--commands info,convert,...]
Exit status 1 if any case gave a traceback, a hang, an undocumented exit code or an unsound output.
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fuzzer  # beside this script


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=1000, help="cases per command")
    parser.add_argument("--seed", type=int, default=13)
    parser.add_argument("--commands", default=",".join(fuzzer.COMMANDS))
    options = parser.parse_args()
    bases = fuzzer.base_files()
    print(f"{options.cases} cases per command, seed {options.seed}, {len(bases)} base files ({bases[0].parent.parent})")
    fuzzer.run_cases("distance", 1, seed=0)  # load the compiled kernels outside the timings
    summaries = []
    header = f"{'command':<9} {'cases':>6} {'tracebacks':>10} {'hangs':>5} {'unsound':>7} {'time s':>7}  exit codes"
    print(header)
    for command in options.commands.split(","):
        summary = fuzzer.run_cases(command, options.cases, seed=options.seed)
        summaries.append(summary)
        codes = ", ".join(f"{code}: {n}" for code, n in sorted(summary.codes.items(), key=lambda item: str(item[0])))
        print(
            f"{command:<9} {summary.cases:>6} {summary.tracebacks:>10} {summary.hangs:>5} {summary.unsound:>7} "
            f"{summary.seconds:>7.1f}  {codes}",
            flush=True,
        )
    total = sum(s.cases for s in summaries)
    print(f"{'total':<9} {total:>6} {sum(s.tracebacks for s in summaries):>10} {sum(s.hangs for s in summaries):>5} "
          f"{sum(s.unsound for s in summaries):>7} {sum(s.seconds for s in summaries):>7.1f}")  # fmt: skip
    for summary in summaries:
        for failure in summary.failures[:5]:
            print(failure)
    return 0 if all(s.ok for s in summaries) else 1


if __name__ == "__main__":
    sys.exit(main())
