"""Archives as inputs: zip, tar (plain, gz, xz) and .bvh.gz read in memory, members named archive::member, the
same reports as the extracted folder, and one line with exit 65 for a corrupt archive, a zip bomb and a member
path that reaches outside."""

import gzip
import io
import json
import tarfile
import zipfile

import pytest

from mocapshape.batch.inputs import collect_inputs
from mocapshape.errors import InputNotFoundError, MotionDataError
from mocapshape.io import archives
from mocapshape.io.bvh import read_bvh, read_many, write_bvh

from conftest import FIXTURES, TINY_BVH, run_cli

CLIPS = ["cmu_131_01_walk.bvh", "cmu_131_03_hop.bvh"]


@pytest.fixture(scope="module")
def packed(tmp_path_factory):
    """The two CMU 131 clips as a folder ``lib/`` (and a tiny clip in ``lib/more/``), and that folder packed as a
    zip, a tar, a tar.gz and a tar.xz."""
    root = tmp_path_factory.mktemp("packed")
    folder = root / "lib"
    (folder / "more").mkdir(parents=True)
    for name in CLIPS:  # 130 frames of each: small archives, quick distances
        write_bvh(read_bvh(FIXTURES / name)[:130], folder / name)
    (folder / "more" / "tiny.bvh").write_text(TINY_BVH)
    (folder / "notes.txt").write_text("not a clip")
    files = sorted(p for p in folder.rglob("*") if p.is_file())
    with zipfile.ZipFile(root / "lib.zip", "w", zipfile.ZIP_DEFLATED) as book:
        for path in files:
            book.write(path, str(path.relative_to(root)))
    for suffix, mode in ((".tar", "w"), (".tar.gz", "w:gz"), (".tar.xz", "w:xz")):
        with tarfile.open(root / f"lib{suffix}", mode, **({"preset": 1} if "xz" in mode else {})) as book:
            book.add(folder, "lib")
    return root


def test_members_are_listed_sorted_and_read_in_memory(packed):
    expected = ["lib/cmu_131_01_walk.bvh", "lib/cmu_131_03_hop.bvh", "lib/more/tiny.bvh"]
    for name in ("lib.zip", "lib.tar", "lib.tar.gz", "lib.tar.xz"):
        assert archives.list_members(packed / name) == expected
        member = f"{packed / name}::lib/more/tiny.bvh"
        motion = read_bvh(member)
        assert motion.source == member and motion.frame_count == 3
    single = packed / "walk.bvh.gz"
    single.write_bytes(gzip.compress((packed / "lib" / CLIPS[0]).read_bytes(), 1))
    assert read_bvh(single).frame_count == 130


def test_collect_inputs_expands_archives_patterns_and_folders_inside(packed):
    zipped = str(packed / "lib.zip")
    names = [entry.path for entry in collect_inputs([zipped])]
    assert names == [
        f"{zipped}::lib/cmu_131_01_walk.bvh",
        f"{zipped}::lib/cmu_131_03_hop.bvh",
        f"{zipped}::lib/more/tiny.bvh",
    ]
    assert [e.path for e in collect_inputs([f"{zipped}::lib/cmu_*.bvh"])] == names[:2]
    assert [e.path for e in collect_inputs([f"{zipped}::lib/more"])] == names[2:]
    assert [e.path for e in collect_inputs([str(packed / "lib.t*")])][:3] == [
        f"{packed / 'lib.tar'}::{member}"
        for member in ("lib/cmu_131_01_walk.bvh", "lib/cmu_131_03_hop.bvh", "lib/more/tiny.bvh")
    ]
    assert len(collect_inputs([zipped, names[0]])) == 4  # an explicit name stays, like a file named twice
    assert len(collect_inputs([zipped, zipped])) == 3  # an archive expands once
    with pytest.raises(InputNotFoundError, match="no BVH member"):
        collect_inputs([f"{zipped}::lib/none*.bvh"])


def test_read_many_reads_each_archive_once_in_input_order(packed):
    xz = packed / "lib.tar.xz"
    names = [
        f"{xz}::lib/more/tiny.bvh",
        str(packed / "lib" / CLIPS[0]),
        f"{xz}::lib/cmu_131_01_walk.bvh",
        f"{xz}::lib/x.bvh",
    ]
    results = read_many(names)
    assert [getattr(motion, "source", None) for motion, _ in results[:3]] == names[:3]
    assert results[1][1] == results[2][1]  # the same bytes, the same digest
    assert isinstance(results[3][0], InputNotFoundError)


@pytest.mark.parametrize("name", ["lib.zip", "lib.tar.xz"])
def test_an_archive_gives_the_report_of_the_extracted_folder(packed, name, monkeypatch):
    """The same report bytes as the folder's once the names are the folder's (run from the archives' folder)."""
    monkeypatch.chdir(packed)
    options = ("--frames", "1:", "--json", "-q", "-j", "1", "--skip-bad", "--label-pattern", "cmu_131_0([0-9])_")
    folder = run_cli("distance", "lib", *options)
    packed_run = run_cli("distance", name, *options)
    assert folder.exit_code == 0 and packed_run.exit_code == 0, packed_run.stderr
    assert packed_run.stdout.replace(f"{name}::lib/", "lib/") == folder.stdout
    report = json.loads(packed_run.stdout)
    assert report["files"] == [f"{name}::lib/cmu_131_01_walk.bvh", f"{name}::lib/cmu_131_03_hop.bvh"]
    assert report["skipped"][0]["file"] == f"{name}::lib/more/tiny.bvh"


def _bad(tmp_path, name: str, data: bytes):
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _zip(entries: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as book:
        for name, data in entries.items():
            book.writestr(name, data)
    return buffer.getvalue()


def test_corrupt_archives_bombs_and_escaping_members_are_one_line_and_exit_65(tmp_path):
    good = _zip({"a.bvh": TINY_BVH.encode(), "b.bvh": TINY_BVH.encode()})
    tar = io.BytesIO()
    with tarfile.open(fileobj=tar, mode="w:gz") as book:
        info = tarfile.TarInfo("../escape.bvh")
        info.size = len(TINY_BVH)
        book.addfile(info, io.BytesIO(TINY_BVH.encode()))
    overlapping = bytearray(good)
    second = overlapping.find(b"PK\x01\x02", overlapping.find(b"PK\x01\x02") + 4)
    overlapping[second + 42 : second + 46] = (0).to_bytes(4, "little")  # the second entry's data is the first's
    cases = {
        "corrupt.zip": (good[:40] + b"\x00" * 64, "not a readable zip archive"),
        "truncated.tar.xz": (_xz_tar()[:300], "not a readable tar archive"),
        "bomb.zip": (_zip({"zeros.bvh": bytes(17 << 20)}), "refused as a possible zip bomb"),
        "overlap.zip": (bytes(overlapping), "overlap; refused as a possible zip bomb"),
        "escape.zip": (_zip({"../escape.bvh": TINY_BVH.encode()}), "has a path outside the archive"),
        "escape.tar.gz": (tar.getvalue(), "has a path outside the archive"),
        "absolute.zip": (_zip({"/etc/clip.bvh": TINY_BVH.encode()}), "has a path outside the archive"),
    }
    for name, (data, message) in cases.items():
        path = _bad(tmp_path, name, data)
        with pytest.raises(MotionDataError, match=message):
            archives.list_members(path)
        result = run_cli("distance", path, "-q", "-j", "1")
        assert result.exit_code == 65, (name, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"Error: {path}") and message in lines[0], (name, lines)
    gz = _bad(tmp_path, "zeros.bvh.gz", gzip.compress(bytes(17 << 20), 9))
    with pytest.raises(MotionDataError, match="possible bomb"):
        read_bvh(gz)
    result = run_cli("info", _bad(tmp_path, "broken.bvh.gz", b"\x1f\x8b not gzip"))
    assert result.exit_code == 65 and "not a readable gzip file" in result.stderr
    assert not list(tmp_path.rglob("*escape*.bvh")) and not (tmp_path.parent / "escape.bvh").exists()


def _xz_tar() -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:xz") as book:
        for name in ("a.bvh", "b.bvh"):
            info = tarfile.TarInfo(name)
            data = TINY_BVH.encode() * 50
            info.size = len(data)
            book.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def test_a_member_name_is_an_input_of_single_file_commands_and_outputs_never_overwrite_the_archive(packed, tmp_path):
    member = f"{packed / 'lib.zip'}::lib/cmu_131_01_walk.bvh"
    result = run_cli("info", "--json", member)
    assert result.exit_code == 0 and json.loads(result.stdout)[0]["file"] == member
    out = tmp_path / "walk.bvh"
    result = run_cli("convert", member, "-o", out, "--frames", "1:30")
    assert result.exit_code == 0, result.stderr
    assert read_bvh(out).frame_count == 29
    result = run_cli("convert", member, "-o", packed / "lib.zip")
    assert result.exit_code == 73 and "would overwrite an input" in result.stderr
    missing = run_cli("info", f"{packed / 'lib.zip'}::lib/none.bvh")
    assert missing.exit_code == 66 and "no BVH member" in missing.stderr
