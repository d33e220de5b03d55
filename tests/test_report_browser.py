"""experiments.report_check: a report opened in headless Chromium loads clean, and the check catches a
missing picture, a picture the browser cannot decode and a script error. Needs Chromium
(``apt-get install chromium``); skipped where none is installed."""

import shutil

import pytest

from experiments.report_check import BROWSERS, check_report, main

BROWSER = next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)
pytestmark = pytest.mark.skipif(BROWSER is None, reason="needs Chromium (apt-get install chromium)")

PNG_1PX = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                        "1f15c4890000000d49444154789c6360000002000100e221bc330000000049454e44ae426082")


def _report(folder):
    folder.mkdir()
    (folder / "a.png").write_bytes(PNG_1PX)
    (folder / "b.png").write_bytes(PNG_1PX)
    (folder / "v.mp4").write_bytes(b"\0")
    (folder / "index.html").write_text("<html><head><title>r</title></head><body><img src='a.png'>"
                                       "<img src='b.png'><a href='v.mp4'>mp4</a><a href='#top'>top</a>"
                                       "<a href='https://example.org/x'>paper</a></body></html>")
    return folder


def test_a_clean_page_loads_clean_and_is_screenshotted(tmp_path, capsys):
    folder = _report(tmp_path / "r")
    assert main([str(folder), "--screenshot", str(tmp_path / "shot.png"), "--width", "400", "--height", "300"]) == 0
    out = capsys.readouterr().out
    assert "3 local links (0 missing), 2 pictures (0 broken), 0 page errors" in out
    assert (tmp_path / "shot.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(folder.glob(".report_check*"))  # its temporary page is gone


def test_it_catches_a_missing_link_an_undecodable_picture_and_a_script_error(tmp_path):
    folder = _report(tmp_path / "r")
    (folder / "v.mp4").unlink()
    (folder / "b.png").write_bytes(b"not a png")
    page = (folder / "index.html").read_text()
    (folder / "index.html").write_text(page.replace("</body>", "<script>undefined_function()</script></body>"))
    result = check_report(folder, BROWSER, None, 400, 300)
    assert not result["ok"] and result["missing"] == ["v.mp4"] and result["broken"] == ["b.png"]
    assert any("undefined_function" in e for e in result["errors"])


def test_bad_input_is_clear(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert "has no index.html" in capsys.readouterr().err
