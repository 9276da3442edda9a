"""CI's share of the mutation fuzzer (tests/fuzz/fuzzer.py): 200 seeded cases of each command, in-process.

The claim: no traceback, no hang, exit codes only in {0, 2, 65, 66, 73} (and close's 1, with its best loop written),
sound outputs where a command succeeds.
``make fuzz N=5000`` runs more cases and prints the table.
"""

import pytest

import fuzzer

CASES = 200


@pytest.fixture(scope="module", autouse=True)
def warm_kernels():
    """Load the compiled kernels once, so no case pays for it against its alarm."""
    fuzzer.run_cases("distance", 1, seed=0)


@pytest.mark.parametrize("command", fuzzer.COMMANDS)
def test_fuzz_cases_give_no_traceback_no_hang_and_only_documented_exit_codes(command):
    summary = fuzzer.run_cases(command, CASES)
    assert summary.cases == CASES
    assert summary.ok, "\n".join(summary.failures)
    # a fuzzer that never gets past the reader, or never trips it, tests little
    assert summary.codes[0] >= CASES // 20 and summary.codes[65] >= CASES // 4, dict(summary.codes)


# Cases of `make fuzz N=5000` (seed 13, over the shared corpus) that found bugs, replayed: a blend over a held frame
# wrote NaN (zero-length intervals on the warp path), a close near the value bound wrote a file it could not read,
# blends of motions whose extreme values gave the two inputs different legs tried to pair their feet (StopIteration).
# Means and modes of a mutated clip lasting 110-240 s (Frame Time 10) with two clips of 0.1-0.4 s ran over a minute
# (their registrations): such a set is now refused.
REGRESSIONS = [("blend", 1955), ("close", 1800), ("blend", 1109), ("blend", 1221), ("blend", 3341)]
REGRESSIONS += [("mean", 822), ("mean", 3870), ("modes", 3998)]


@pytest.mark.parametrize("command, case", REGRESSIONS)
def test_fuzz_cases_that_found_bugs_stay_fixed(command, case):
    if fuzzer.base_files()[0].parent.parent != fuzzer.SHARED_BVH:
        pytest.skip(f"replays cases over the real-file corpus {fuzzer.SHARED_BVH}, not present")
    summary = fuzzer.run_cases(command, 1, first=case)
    assert summary.cases == 1 and summary.ok, "\n".join(summary.failures)
