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
    assert np.allclose(last.point_data["displacement"][:, 2], -0.002)
    assert not list((tmp_path / "run").glob("*.tmp"))


def test_times_must_increase_and_names_be_plain(tmp_path):
    body = SoftBody(softsim.box_mesh(divisions=(1, 1, 1)), Material(1e5, 0.3))
    series = VTUSeries(tmp_path, "s")
    series.write(body, 0.5)
    with pytest.raises(ValueError, match="increase"):
        series.write(body, 0.5)
    with pytest.raises(ValueError, match="plain file name"):
        VTUSeries(tmp_path, "a/b")
