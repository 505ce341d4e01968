"""viz.screenshot's checks: what is missing is said in one line, before any viewer starts."""

import socket

from viz import screenshot


def test_a_missing_vulkan_driver_is_one_line_not_a_panic(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(screenshot, "VULKAN_DRIVER_FOLDERS", (str(tmp_path / "none"),))
    monkeypatch.delenv("VK_ICD_FILENAMES", raising=False)
    monkeypatch.delenv("VK_DRIVER_FILES", raising=False)
    monkeypatch.setattr(screenshot.sys, "platform", "linux")
    rrd = tmp_path / "run.rrd"
    rrd.write_bytes(b"")
    assert screenshot.main([str(rrd), str(tmp_path / "out.png")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mesa-vulkan-drivers" in err
    assert not (tmp_path / "out.png").exists()


def test_bad_arguments_and_a_missing_recording(tmp_path, capsys):
    assert screenshot.main([str(tmp_path / "run.rrd")]) == 2
    assert "usage" in capsys.readouterr().err
    assert screenshot.main([str(tmp_path / "run.rrd"), str(tmp_path / "x.png"), "late"]) == 2
    assert "invalid float value" in capsys.readouterr().err
    assert screenshot.main([str(tmp_path / "run.rrd"), str(tmp_path / "x.png")]) == 1
    assert "no such recording" in capsys.readouterr().err


def test_the_port_is_free():
    port = screenshot.free_port()
    with socket.socket() as listener:  # nothing holds it: it can be bound again
        listener.bind(("127.0.0.1", port))
