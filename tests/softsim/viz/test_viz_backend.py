"""Importing and using softsim.viz never switches matplotlib's backend or loads pyplot."""
import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import sys
    import matplotlib
    matplotlib.use("svg")
    import numpy as np
    import softsim.viz as viz
    from softsim.mesh import box_mesh
    mesh = box_mesh(divisions=(2, 1, 1))
    out = sys.argv[1]
    viz.render_surface(mesh, path=out + "/s.png")
    viz.render_gait_animation(mesh, [mesh.vertices, mesh.vertices + 0.1], out + "/a.gif", view="top")
    viz.plot_path(np.zeros((2, 3)), path=out + "/p.png")
    viz.plot_states(np.zeros((2, 3)), path=out + "/t.png")
    print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
""")


def test_backend_untouched_and_no_pyplot(tmp_path):
    result = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path)], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["svg", "False"]
    assert {p.name for p in tmp_path.iterdir()} == {"s.png", "a.gif", "p.png", "t.png"}
