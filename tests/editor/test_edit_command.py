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
    for bad, message in (("strong", "expected hard, geodesic or a positive number"), ("-1", "positive number")):
        assert main(["edit", str(surf), "--weights", bad, "--no-browser"]) == 2
        assert message in capsys.readouterr().err


def test_edit_names_a_port_in_use(tmp_path, capsys):
    import socket
    surf = tmp_path / "ball.obj"
    write_mesh(surf, generate("sphere_triangles", level=1))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["edit", str(surf), "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert f"--port {port}: cannot listen on 127.0.0.1:{port}" in err and "0 for a free one" in err


def test_edit_serves_the_selection_file_and_stops_on_ctrl_c(tmp_path):
    import re
    import signal
    import subprocess
    import sys
    import time
    import urllib.request
    surf = tmp_path / "ball.obj"
    mesh = generate("sphere_triangles", level=2)
    write_mesh(surf, mesh)
    z = mesh.points[:, 2]
    sel = tmp_path / "sel.json"
    sel.write_text(json.dumps({"anchors": [int(i) for i in (z < -0.5).nonzero()[0]],
                               "handles": [int(i) for i in (z > 0.8).nonzero()[0]], "move": [0, 0, 0.2]}))
    proc = subprocess.Popen([sys.executable, "-m", "polyfem", "edit", str(surf), "--selection", str(sel),
                             "--no-browser", "-o", str(tmp_path / "out"), "--weights", "2", "--element", "uniform"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        address = re.search(r"http://127\.0\.0\.1:\d+/", line).group(0)
        for _ in range(200):
            status = json.loads(urllib.request.urlopen(address + "status", timeout=10).read())
            if status["state"] != "building":
                break
            time.sleep(0.05)
        assert status["state"] == "ready", status
        info = json.loads(urllib.request.urlopen(address + "info", timeout=10).read())
        assert info["selection"]["move"] == [0, 0, 0.2] and info["vertices"] == mesh.n_vertices
        # the command line's options win over the file's (which names none)
        assert info["selection"]["weights"] == 2.0 and info["selection"]["element"] == "uniform"
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0 and "stopped" in err
