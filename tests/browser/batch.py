#!/usr/bin/env python3
"""tests/browser/batch.py - drives the batch page (static/batch.html) in headless Chromium,
with the DevTools client of tests/browser/dashboard.py.

usage: batch.py BASE_URL [SCREENSHOT_DIR]

Checks, as a user would see them:
  1. a 2 x 3 sweep submitted from the page's text box is selected and runs to "succeeded"
     with the progress at 6/6 (the SSE stream drives the page);
  2. the table has 6 rows; clicking a metric's header sorts the rows by it, ascending, then
     descending;
  3. the heat map is loaded; a click on the cell (len = 110, u = 8) opens that cell's run in
     the runs dashboard (/#run=<id>, the id the table lists for that cell).
Exit 0 on success, 1 on a failed check, 77 when Chromium cannot be started.
"""
import json
import os
import shutil
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from dashboard import WS, Page, start_browser  # noqa: E402

BALLOON = {
    "name": "balloon", "seed": 3,
    "points": [{"name": "anchor", "kind": "fixed", "position_m": [0, 0, 0]},
               {"name": "balloon", "position_m": [0, 0, 100], "mass_kg": 20,
                "body": {"diameter_m": 3, "net_buoyancy_N": 800}}],
    "lines": [{"name": "tether", "from": "anchor", "to": "balloon", "length_m": 100,
               "elements": 4}],
    "environment": {"wind": {"profile": "constant", "speed_m_s": 5,
                             "turbulence": {"model": "von_karman"}}},
    "simulation": {"duration_s": 2, "dt_s": 0.001, "output_dt_s": 0.5, "initial": "as_given"},
}
BATCH = {
    "name": "browser-sweep", "base": {"scenario": BALLOON},
    "sweep": {"axes": [{"name": "len", "pointer": "/lines/0/length_m", "values": [90, 110]},
                       {"name": "u", "pointer": "/environment/wind/speed_m_s",
                        "values": [4, 6, 8]}]},
    "metrics": ["channels.balloon.x.max", "tension_max.tether"],
}


def main():
    base = sys.argv[1].rstrip("/")
    shots = sys.argv[2] if len(sys.argv) > 2 else None
    profile = tempfile.mkdtemp(prefix="aerotether-chromium-")
    proc, url = start_browser(profile)
    t_start = time.time()
    try:
        p = Page(WS(url))
        p.call("Page.enable")
        p.call("Runtime.enable")
        p.call("Emulation.setDeviceMetricsOverride", width=1400, height=1000,
               deviceScaleFactor=1, mobile=False)
        p.call("Page.navigate", url=base + "/static/batch.html")
        p.wait("document.readyState === 'complete' && !!document.getElementById('def')",
               "the batch page")
        p.js(f"document.getElementById('def').value = {json.dumps(json.dumps(BATCH))}")
        p.js("document.getElementById('submit').click()")
        bid = p.wait("(/batch=([0-9a-f]{32})/.exec(location.hash) || [])[1]",
                     "the submitted batch selected")
        print(f"submitted batch {bid}")
        p.wait("document.getElementById('title').textContent.includes('succeeded')",
               "the batch to succeed", 90)
        p.wait("document.querySelector('.kv-done b') && "
               "document.querySelector('.kv-done b').textContent === '6/6'", "progress 6/6")
        n = p.wait("(() => { const r = [...document.querySelectorAll('#table tbody tr')];"
                   " return r.length === 6 && r.every(x => x.innerText.includes('succeeded'))"
                   " && r.length; })()", "6 table rows, all succeeded")
        print(f"table rows: {n}")
        # sort by the metric, ascending then descending
        col = "tension_max.tether"
        idx = p.js(f"[...document.querySelectorAll('#table th')].findIndex(t => t.dataset.col "
                   f"=== '{col}')")
        assert idx >= 0, "no tension_max.tether column"
        values = ("[...document.querySelectorAll('#table tbody tr')].map(r => "
                  f"+r.cells[{idx}].textContent)")
        p.js(f"document.querySelectorAll('#table th')[{idx}].click()")
        asc = p.js(values)
        assert asc == sorted(asc), f"not ascending: {asc}"
        p.js(f"document.querySelectorAll('#table th')[{idx}].click()")
        desc = p.js(values)
        assert desc == sorted(desc, reverse=True), f"not descending: {desc}"
        print(f"sorted by {col}: {asc[0]:.6g} .. {asc[-1]:.6g}")
        # the heat map, and a click on the cell (len = 110, u = 8)
        p.wait("(() => { const i = document.getElementById('heat-img');"
               " return i.complete && i.naturalWidth > 0; })()", "the heat map image")
        if shots:
            p.screenshot(os.path.join(shots, "batch-page.png"))
        # the heat map's layout arrives with its own request: wait for it too (without it the
        # click position is NaN)
        p.wait("layout !== null && layout.cell_w > 0", "the heat map's layout")
        want = p.js("table.rows.find(r => r.axes.len === 110 && r.axes.u === 8).run_id")
        xy = p.js("(() => { const i = document.getElementById('heat-img'), b = i.getBoundingClientRect();"
                  " const k = i.clientWidth / i.naturalWidth;"
                  " return [b.left + (layout.x0 + 2.5 * layout.cell_w) * k,"
                  "         b.top + (layout.y0 + 1.5 * layout.cell_h) * k]; })()")
        for kind in ("mousePressed", "mouseReleased"):
            p.call("Input.dispatchMouseEvent", type=kind, x=xy[0], y=xy[1], button="left",
                   clickCount=1)
        got = p.wait("location.pathname === '/' && (/run=([0-9a-f]{32})/.exec(location.hash)"
                     " || [])[1]", "the cell's run opened in the dashboard")
        assert got == want, f"opened run {got}, the table says {want}"
        print(f"heat-map cell (len 110, u 8) opened run {got}")
        print(f"batch browser test passed in {time.time() - t_start:.1f} s")
        return 0
    except AssertionError as e:
        print(f"batch.py: FAILED: {e}", file=sys.stderr)
        return 1
    finally:
        proc.kill()
        proc.wait()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
