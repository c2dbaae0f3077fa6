"""VTUSeries: numbered frames and a ParaView .pvd index that is valid after every frame."""
import xml.etree.ElementTree as ET

import meshio
import numpy as np
import pytest

import softsim
from softsim.body import SoftBody
from softsim.io import VTUSeries
from softsim.material import Material


def read_index(path):
    root = ET.parse(path).getroot()
    assert root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_index_lists_every_frame_written_so_far(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(tmp_path / "run", "beam")
    for k, t in enumerate([0.0, 0.01, 0.02]):
        x = body.rest_positions.copy()
        x[:, 2] -= 0.001 * k
        body.positions = x
        series.write(body, t)
        frames = read_index(series.index_path)      # valid even if the run stopped here
        assert [f[0] for f in frames] == [0.0, 0.01, 0.02][:k + 1]
    assert [f[1] for f in frames] == ["beam_000000.vtu", "beam_000001.vtu", "beam_000002.vtu"]
    last = meshio.read(tmp_path / "run" / frames[-1][1])
    assert np.allclose(last.point_data["displacement_m"][:, 2], -0.002)
    assert not list((tmp_path / "run").glob("*.tmp"))


def test_times_must_increase_and_names_be_plain(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(tmp_path, "s")
    series.write(body, 0.5)
    with pytest.raises(ValueError, match="increase"):
        series.write(body, 0.5)
    with pytest.raises(ValueError, match="plain file name"):
        VTUSeries(tmp_path, "a/b")


def _frames_on_disk(folder, name="beam"):
    return sorted(p.name for p in folder.glob(f"{name}_*.vtu"))


def _series(folder, n, name="beam"):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(folder, name)
    for k in range(n):
        series.write(body, 0.01 * k)
    return series


def test_a_shorter_rerun_removes_the_earlier_series_frames(tmp_path):
    """A rerun into the same folder (after Ctrl-C, or with fewer steps) leaves no frame its index
    does not list."""
    _series(tmp_path, 5)
    series = _series(tmp_path, 2)
    assert _frames_on_disk(tmp_path) == ["beam_000000.vtu", "beam_000001.vtu"]
    assert [f for _, f in read_index(series.index_path)] == _frames_on_disk(tmp_path)


def test_the_earlier_index_is_emptied_before_its_frames_go(tmp_path):
    _series(tmp_path, 3)
    series = VTUSeries(tmp_path, "beam")  # interrupted before its first frame
    assert read_index(series.index_path) == [] and _frames_on_disk(tmp_path) == []


def test_unlisted_frames_that_continue_the_numbering_are_removed_too(tmp_path):
    """An interrupted rerun by an earlier softsim left frames 2-4 of a longer run unlisted (and an
    interruption between a frame and its index leaves one)."""
    _series(tmp_path, 5)
    index = tmp_path / "beam.pvd"
    text = index.read_text()
    index.write_text("\n".join(line for line in text.splitlines()
                               if not any(f"beam_00000{k}" in line for k in (2, 3, 4))))
    assert len(read_index(index)) == 2 and len(_frames_on_disk(tmp_path)) == 5
    _series(tmp_path, 1)
    assert _frames_on_disk(tmp_path) == ["beam_000000.vtu"]


def test_files_the_series_did_not_write_are_kept(tmp_path):
    """Only NAME_NNNNNN.vtu files the earlier index lists (or that continue it) go: not another
    series' frames, not a file the index names otherwise, not frames beyond a gap."""
    _series(tmp_path, 2)
    _series(tmp_path, 2, name="other")
    keep = ["beam_extra.vtu", "beam_000009.vtu", "notes.txt", "sub/beam_000000.vtu", "beam_00001.vtu"]
    for name in keep:
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("not the series'\n")
    index = tmp_path / "beam.pvd"
    foreign = '<DataSet timestep="9" file="beam_extra.vtu"/><DataSet timestep="10" file="sub/beam_000000.vtu"/>'
    index.write_text(index.read_text().replace("</Collection>", foreign + "</Collection>"))
    _series(tmp_path, 1)
    assert _frames_on_disk(tmp_path) == ["beam_000000.vtu", "beam_000009.vtu", "beam_00001.vtu", "beam_extra.vtu"]
    assert all((tmp_path / name).read_text() == "not the series'\n" for name in keep)
    assert _frames_on_disk(tmp_path, "other") == ["other_000000.vtu", "other_000001.vtu"]


def test_no_index_or_a_foreign_one_removes_nothing(tmp_path):
    for name in ("beam_000000.vtu", "beam_000001.vtu"):
        (tmp_path / name).write_text("a user's file\n")
    VTUSeries(tmp_path, "beam")
    (tmp_path / "beam.pvd").write_text("<notes>beam_000000.vtu</notes>\n")
    VTUSeries(tmp_path, "beam")
    assert _frames_on_disk(tmp_path) == ["beam_000000.vtu", "beam_000001.vtu"]
    assert (tmp_path / "beam.pvd").read_text() == "<notes>beam_000000.vtu</notes>\n"
