"""`dvc plots show` works offline: the project's HTML template (.dvc/plots/offline.html, set
in .dvc/config) inlines vega, vega-lite and vega-embed, so the page loads nothing remote and
the plot is drawn with the network off."""

import re
import shutil
import subprocess

import pytest

from tests.conftest import ROOT, VENV_BIN, run_env

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
REMOTE = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", re.I)


def plots_page(tmp_path):
    proj = tmp_path / "proj"
    (proj / ".dvc/plots").mkdir(parents=True)
    for rel in (".dvc/config", ".dvc/plots/offline.html"):
        shutil.copy(ROOT / rel, proj / rel)
    (proj / "dvc.yaml").write_text("plots:\n  - curve.csv:\n      x: step\n      y: loss\n")
    (proj / "curve.csv").write_text("step,loss\n" + "".join(f"{i},{1 / (i + 1):.4f}\n" for i in range(20)))
    r = subprocess.run(
        [str(VENV_BIN / "dvc"), "plots", "show", "-o", "out"],
        cwd=proj,
        env=run_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    return proj / "out/index.html"


def test_plots_page_references_no_remote_resource(tmp_path):
    page = plots_page(tmp_path).read_text()
    assert "vegaEmbed(" in page and "cdn.jsdelivr" not in page
    assert not REMOTE.search(page), REMOTE.search(page).group(0)


@pytest.mark.skipif(CHROMIUM is None, reason="Debian chromium is not installed (make setup installs it)")
def test_plots_page_draws_the_plot_without_network(tmp_path):
    page = plots_page(tmp_path)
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
        "--proxy-server=127.0.0.1:9",
        "--proxy-bypass-list=<-loopback>",  # any remote fetch would fail
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=5000",
        "--dump-dom",
        page.as_uri(),
    ]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True).stdout
    assert re.search(r"<(svg|canvas)[^>]*class=\"marks\"", dom), dom[-2000:]
