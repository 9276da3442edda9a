"""The mean and modes commands: outputs, the report, aligned inputs, gait bands, bad input."""

import json

import pytest

from mocapshape.io.bvh import read_bvh, write_bvh

from conftest import FIXTURES, run_cli


@pytest.fixture(scope="module")
def clips(tmp_path_factory):
    folder = tmp_path_factory.mktemp("walks")
    walk = read_bvh(FIXTURES / "cmu_131_01_walk.bvh")
    for k, start in enumerate((300, 420, 540)):
        write_bvh(walk.frames(start, start + 120), folder / f"walk_{k}.bvh")
    return folder


def test_mean_writes_the_mean_its_report_and_the_aligned_inputs(clips, tmp_path):
    out, report, aligned = tmp_path / "mean.bvh", tmp_path / "mean.json", tmp_path / "aligned"
    result = run_cli("mean", clips, "-o", out, "--report", report, "--aligned", aligned)
    assert result.exit_code == 0, result.stderr
    assert "mean of 3 motions" in result.stderr and "energy" in result.stderr
    mean = read_bvh(out)
    document = json.loads(report.read_text())
    assert document["frames"] == mean.frame_count and document["converged"] and len(document["registered"]) == 3
    energies = [h["energy"] for h in document["history"]]
    assert all(b <= a for a, b in zip(energies, energies[1:]))
    written = sorted(p.name for p in aligned.iterdir())
    assert written == ["walk_0.bvh", "walk_1.bvh", "walk_2.bvh"]
    assert read_bvh(aligned / "walk_1.bvh").frame_count == mean.frame_count


def test_mean_of_the_gait_cycles_of_a_take_draws_the_bands(tmp_path):
    plot, report = tmp_path / "bands.png", tmp_path / "cycles.json"
    take = FIXTURES / "cmu_12_01_walk.bvh"
    result = run_cli("mean", "--cycles", take, "--range", "1:", "--plot", plot, "--report", report, "--no-footplants")
    assert result.exit_code == 0, result.stderr
    assert "gait cycles of the" in result.stderr and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bands = json.loads(report.read_text())["bands"]
    assert set(bands["angles"]) == {"hip", "knee", "ankle"} and len(bands["percent"]) == 101


def test_modes_writes_plus_and_minus_one_and_two_deviations(clips, tmp_path):
    folder = tmp_path / "modes"
    result = run_cli("modes", clips, "-k", "1", "-o", folder, "--no-footplants")
    assert result.exit_code == 0, result.stderr
    names = sorted(p.name for p in folder.iterdir())
    assert names == sorted(["mean.bvh", "modes.json"] + [f"mode1_{d:+d}sd.bvh" for d in (-2, -1, 1, 2)])
    assert "mode 1:" in result.stdout and "% of the variance" in result.stdout
    assert json.loads((folder / "modes.json").read_text())["modes"]["components"] == 1


def test_bad_input_and_no_convergence(clips, tmp_path):
    out = tmp_path / "mean.bvh"
    refused = run_cli("mean", clips / "walk_0.bvh", FIXTURES / "pybvh_test1_mixed_orders.bvh", "-o", out)
    assert refused.exit_code == 65 and "do not share a skeleton" in refused.stderr and not out.exists()
    stuck = run_cli("mean", clips, "--max-iterations", "0", "-o", out)
    assert stuck.exit_code == 1 and "did not converge" in stuck.stderr and not out.exists()
    kept = run_cli("mean", clips, "--max-iterations", "0", "--keep-last", "-o", out)
    assert kept.exit_code == 1 and out.exists()
    one = run_cli("mean", clips / "walk_0.bvh", "-o", out)
    assert one.exit_code == 0 and read_bvh(out).frame_count == 120
    assert run_cli("mean", clips).exit_code == 2  # nothing to write
    assert run_cli("modes", clips / "walk_0.bvh", "-o", tmp_path / "m").exit_code == 2
