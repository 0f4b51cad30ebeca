"""``polyfem edit``: what it refuses before it serves."""

import json

from polyfem.commands import main
from polyfem.mesh.generate import generate
from polyfem.mesh.io import write_mesh


def test_edit_refuses_a_volume_mesh_and_a_bad_selection(tmp_path, capsys):
    vol = tmp_path / "cube.vtu"
    write_mesh(vol, generate("tets", level=1))
    assert main(["edit", str(vol), "--no-browser"]) == 2
    assert "the editor takes surface meshes" in capsys.readouterr().err
    surf = tmp_path / "ball.obj"
    write_mesh(surf, generate("sphere_triangles", level=2))
    sel = tmp_path / "sel.json"
    sel.write_text(json.dumps({"handles": [10**6]}))
    assert main(["edit", str(surf), "--selection", str(sel), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert str(sel) in err and "handles has vertex 1000000" in err
    assert main(["edit", str(surf), "-o", "/proc/x", "--no-browser"]) == 2
    assert "-o: /proc/x is under /proc" in capsys.readouterr().err
