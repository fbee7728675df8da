"""The report renders in headless Chromium (Debian's `chromium`, installed by `make setup`)."""

import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from pipeline.report.build import build
from tests.report.test_report import synthetic_inputs

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(CHROMIUM is None, reason="Debian chromium is not installed (make setup installs it)")
def test_report_renders_in_headless_chromium(tmp_path):
    build(synthetic_inputs(), tmp_path / "site")
    shot = tmp_path / "shot.png"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--window-size=1200,1600",
        f"--screenshot={shot}",
        (tmp_path / "site" / "index.html").as_uri(),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    img = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    assert img.std() > 10  # text, tables and figures, not a blank page
