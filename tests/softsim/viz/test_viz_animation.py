"""render_gait_animation: a GIF (or MP4) with one frame per position set and fixed axes."""
import imageio_ffmpeg
import numpy as np
import pytest

from softsim.errors import ConfigError
from softsim.viz import animation, render_gait_animation
from softsim.viz.animation import display_bounds, frame_face_values


def sliding(mesh, n_frames=4, step=0.010):
    """Frames of ``mesh`` translated by ``step`` metres along +x per frame."""
    return [mesh.vertices + np.array([i * step, 0.0, 0.0]) for i in range(n_frames)]


def body_centre_column(rgb, saturated):
    """Mean column of the strongly coloured pixels (body plus the fixed colour bar)."""
    return np.nonzero(saturated(rgb))[1].mean()


@pytest.mark.parametrize("view", ["3d", "top"])
def test_gif_has_one_frame_per_position_set_of_the_figure_size(slab, tmp_path, view, read_frames, assert_not_blank):
    out = render_gait_animation(slab, sliding(slab, 5), tmp_path / "walk.gif", view=view, figsize=(4.0, 3.0), dpi=60)
    assert out == tmp_path / "walk.gif" and out.stat().st_size > 0
    frames = read_frames(out)
    assert len(frames) == 5
    assert all(f.shape == (180, 240, 3) for f in frames)
    assert_not_blank(frames[0])


@pytest.mark.parametrize("view", ["3d", "top"])
def test_fixed_axes_show_the_motion(slab, tmp_path, view, read_frames, saturated):
    frames = read_frames(render_gait_animation(slab, sliding(slab), tmp_path / "walk.gif", view=view))
    columns = [body_centre_column(f, saturated) for f in frames]
    assert np.all(np.diff(columns) > 1.0), f"the body does not move right across frames: {columns}"


def test_wider_bounds_draw_the_body_smaller(slab, tmp_path, read_frames, saturated):
    auto = read_frames(render_gait_animation(slab, sliding(slab, 2), tmp_path / "auto.gif", view="top"))[0]
    wide = read_frames(render_gait_animation(slab, sliding(slab, 2), tmp_path / "wide.gif", view="top",
                                             bounds=[(-0.2, -0.2), (0.3, 0.2)]))[0]
    assert saturated(wide).sum() < 0.8 * saturated(auto).sum()


def test_titles_must_match_the_frames(slab, tmp_path):
    with pytest.raises(ValueError, match="one entry per frame"):
        render_gait_animation(slab, sliding(slab, 3), tmp_path / "a.gif", titles=["only one"])


def test_rejects_frames_of_the_wrong_shape(slab, tmp_path):
    with pytest.raises(ValueError, match=r"\(54, 3\)"):
        render_gait_animation(slab, [np.zeros((10, 3))], tmp_path / "a.gif")


def test_rejects_unknown_view_and_extension(slab, tmp_path):
    with pytest.raises(ValueError, match="view"):
        render_gait_animation(slab, sliding(slab, 2), tmp_path / "a.gif", view="side")
    with pytest.raises(ValueError, match=".gif or .mp4"):
        render_gait_animation(slab, sliding(slab, 2), tmp_path / "a.avi")


def test_mp4_without_any_ffmpeg_says_so(slab, tmp_path, monkeypatch):
    monkeypatch.setattr(animation, "ffmpeg_executable", lambda: None)
    with pytest.raises(ConfigError, match="imageio-ffmpeg"):
        render_gait_animation(slab, sliding(slab, 2), tmp_path / "walk.mp4")
    assert not (tmp_path / "walk.mp4").exists()


def test_mp4_is_a_real_h264_movie_without_a_system_ffmpeg(slab, tmp_path, monkeypatch, assert_not_blank):
    """The ffmpeg bundled by imageio-ffmpeg (a dependency) is used: no ffmpeg on the PATH needed."""
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    out = render_gait_animation(slab, sliding(slab, 3), tmp_path / "walk.mp4", figsize=(4.0, 3.0), dpi=60)
    data = out.read_bytes()
    assert len(data) > 0 and data[4:8] == b"ftyp", "not an ISO base-media (MP4) file"
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3) for f in reader]
    assert meta["codec"].startswith("h264") and tuple(meta["size"]) == (240, 180)
    assert len(frames) == 3
    assert_not_blank(frames[0])


def test_default_values_are_displacement_in_mm_per_face(slab):
    frames = np.array(sliding(slab, 3))
    faces = slab.boundary_faces()
    values = frame_face_values(slab, frames, faces, None)
    np.testing.assert_allclose(values, np.array([0.0, 10.0, 20.0])[:, None] * np.ones(len(faces)))


def test_values_per_vertex_per_face_for_all_or_each_frame(slab):
    frames = np.array(sliding(slab, 2))
    faces = slab.boundary_faces()
    per_vertex = slab.vertices[:, 0]
    expected = per_vertex[faces].mean(axis=1)
    np.testing.assert_allclose(frame_face_values(slab, frames, faces, per_vertex), [expected, expected])
    per_frame_face = np.arange(2 * len(faces), dtype=float).reshape(2, -1)
    np.testing.assert_array_equal(frame_face_values(slab, frames, faces, per_frame_face), per_frame_face)
    with pytest.raises(ValueError, match="per vertex or boundary face"):
        frame_face_values(slab, frames, faces, np.ones((3, slab.n_vertices)))


def test_bounds_default_to_all_frames_and_override_x_y_only(slab):
    frames_mm = 1e3 * np.array(sliding(slab, 3))
    lo, hi = display_bounds(frames_mm, None)
    np.testing.assert_allclose(lo, [0.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(hi, [60.0, 10.0, 5.0])
    lo, hi = display_bounds(frames_mm, [(-0.1, -0.05), (0.2, 0.05)])
    np.testing.assert_allclose(lo, [-100.0, -50.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(hi, [200.0, 50.0, 5.0])
    with pytest.raises(ValueError, match="hi > lo"):
        display_bounds(frames_mm, [(0.1, 0.0), (0.0, 0.1)])


def test_top_and_3d_views_side_by_side_the_close_up_follows_the_body(slab, tmp_path, read_frames, saturated):
    """view="top+3d": in the top view (left half) the body moves right across the frames; the 3-D
    close-up (right half, left of its colour bar) stays centred on it."""
    frames = read_frames(render_gait_animation(slab, sliding(slab, 4, step=0.03), tmp_path / "walk.gif",
                                               view="top+3d", figsize=(9.0, 3.6), dpi=60))
    width = frames[0].shape[1]
    top = [body_centre_column(f[:, : width // 2], saturated) for f in frames]
    close = [body_centre_column(f[:, width // 2: int(0.8 * width)], saturated) for f in frames]
    assert np.all(np.diff(top) > 2.0), top
    assert np.ptp(close) < 0.2 * np.ptp(top), (top, close)
