#!/usr/bin/env python3
"""tests/browser/dashboard.py - drives the dashboard (static/index.html) in headless
Chromium over the DevTools protocol, with the Python standard library only (a minimal
WebSocket client below: no npm, no pip).

usage: dashboard.py BASE_URL [SCREENSHOT_DIR]

Checks, as a user would see them:
  1. the page lists the runnable examples (lar-spherical selected);
  2. "Run example" submits it; the run appears in the list and is selected;
  3. while it runs the views fill in; it ends "succeeded";
  4. the four rendered views are loaded <img> elements pointing at
     /v1/runs/{id}/render/{view}.png, and the channel plot has drawn its samples;
  5. with tcom365-thunderstorm selected, "Statics" shows the equilibrium table (the
     aerostat pitched 5.4 deg nose up, the tether's end tensions) and "Stability" shows
     "stable" and the 8 least-damped modes with numbers;
  6. an invalid edited scenario sent to "Statics" shows the API's JSON pointer and message;
  7. the finished run's key figures (E max, P max, winch tensions, speed) match its result,
     a second channel adds a second series, dragging on the plot zooms (the x range
     shrinks) and "Reset zoom" restores it;
  8. "Edit and rerun" loads the run's exact scenario; the edited text runs as a new run,
     and "Compare runs" overlays both runs on one plot;
  9. a run that diverges shows its error card (code, where, time, hint), and a run with
     slack elements shows the warnings banner.
Exit 0 on success, 1 on a failed check, 77 when Chromium cannot be started.
"""
import base64
import json
import os
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import time
import urllib.request

TIMEOUT_S = 60


class WS:
    """The client side of RFC 6455, enough for the DevTools protocol."""

    def __init__(self, url):
        assert url.startswith("ws://")
        hostport, path = url[5:].split("/", 1)
        host, port = hostport.split(":")
        self.s = socket.create_connection((host, int(port)), timeout=TIMEOUT_S)
        key = base64.b64encode(os.urandom(16)).decode()
        self.s.sendall(
            (f"GET /{path} HTTP/1.1\r\nHost: {hostport}\r\nUpgrade: websocket\r\n"
             f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
             "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.s.recv(1)
            if not chunk:
                raise OSError("websocket handshake failed")
            head += chunk
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise OSError("websocket handshake refused: " + head.decode(errors="replace"))
        self.buf = b""

    def send(self, text):
        data = text.encode()
        n = len(data)
        hdr = bytes([0x81])
        if n < 126:
            hdr += bytes([0x80 | n])
        elif n < 65536:
            hdr += bytes([0x80 | 126]) + struct.pack("!H", n)
        else:
            hdr += bytes([0x80 | 127]) + struct.pack("!Q", n)
        mask = os.urandom(4)
        self.s.sendall(hdr + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.s.recv(1 << 20)
            if not chunk:
                raise OSError("websocket closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        msg = b""
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._read(8))[0]
            payload = self._read(n)
            op = b0 & 0x0F
            if op == 0x8:
                raise OSError("websocket closed by the browser")
            if op in (0x9, 0xA):  # ping/pong: ignore
                continue
            msg += payload
            if b0 & 0x80:
                return msg.decode()


class Page:
    def __init__(self, ws):
        self.ws = ws
        self.next_id = 0

    def call(self, method, **params):
        self.next_id += 1
        mid = self.next_id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params}))
        while True:
            m = json.loads(self.ws.recv())
            if m.get("id") == mid:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})

    def js(self, expr):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expr}: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait(self, expr, what, timeout_s=TIMEOUT_S):
        t0 = time.time()
        while time.time() - t0 < timeout_s:
            v = self.js(expr)
            if v:
                return v
            time.sleep(0.1)
        raise AssertionError(f"timed out ({timeout_s} s) waiting for: {what}")

    def screenshot(self, path):
        r = self.call("Page.captureScreenshot", format="png", captureBeyondViewport=True)
        with open(path, "wb") as f:
            f.write(base64.b64decode(r["data"]))


def start_browser(profile):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if not exe:
        print("dashboard.py: chromium not found", file=sys.stderr)
        sys.exit(77)
    args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", "--disable-dev-shm-usage", f"--user-data-dir={profile}",
            "--remote-debugging-port=0", "--window-size=1280,900", "about:blank"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    port_file = os.path.join(profile, "DevToolsActivePort")
    t0 = time.time()
    while not os.path.exists(port_file) or os.path.getsize(port_file) == 0:
        if proc.poll() is not None or time.time() - t0 > 20:
            proc.kill()
            print("dashboard.py: chromium did not start", file=sys.stderr)
            sys.exit(77)
        time.sleep(0.05)
    port = int(open(port_file).read().split()[0])
    for _ in range(100):
        try:
            targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
            page = next(t for t in targets if t.get("type") == "page")
            return proc, page["webSocketDebuggerUrl"]
        except (OSError, StopIteration):
            time.sleep(0.05)
    proc.kill()
    sys.exit(77)


def cell(p, table_row, key):
    """The text of the analysis panel's cell data-k=key in the row headed table_row."""
    return p.js(
        "(() => { for (const tr of document.querySelectorAll('#a-body tbody tr'))"
        f"  if (tr.querySelector('th').textContent === {json.dumps(table_row)})"
        f"    return tr.querySelector('[data-k={json.dumps(key)}]').textContent;"
        "  return null; })()")


def number(text, what):
    try:
        return float(text)
    except (TypeError, ValueError):
        raise AssertionError(f"{what}: not a number: {text!r}")


def analyses(p, shots):
    """Statics and Stability on tcom365-thunderstorm (its expected output: docs/api.md)."""
    ex = "tcom365-thunderstorm"
    assert ex in p.js("[...document.querySelectorAll('#examples option')].map(o => o.value)")
    p.js(f"(() => {{ const s = document.getElementById('examples'); s.value = {json.dumps(ex)};"
         "  s.dispatchEvent(new Event('change')); })()")
    done = "(() => { const a = document.getElementById('analysis');" \
           " return !a.hidden && a.dataset.kind === '%s' && a.dataset.state === 'done'; })()"

    p.js("document.getElementById('statics').click()")
    p.wait(done % "statics", "the statics panel", 20)
    title = p.js("document.getElementById('a-title').textContent")
    assert ex in title, title
    theta = number(cell(p, "aerostat", "theta"), "aerostat pitch")
    alpha = number(cell(p, "aerostat", "alpha"), "aerostat alpha")
    x = number(cell(p, "aerostat", "x"), "aerostat x")
    z = number(cell(p, "aerostat", "z"), "aerostat z")
    assert abs(theta - 5.4) <= 0.1, f"pitch {theta} deg, expected 5.4 +- 0.1"
    assert abs(alpha - 5.4) <= 0.1, f"alpha {alpha} deg, expected 5.4 +- 0.1"
    assert abs(x - 447.6) <= 1 and abs(z - 2691.1) <= 1, (x, z)
    ta = number(cell(p, "tether", "ta"), "tether tension a")
    tb = number(cell(p, "tether", "tb"), "tether tension b")
    length = number(cell(p, "tether", "len"), "tether length")
    assert 1e4 < ta < tb < 1e5 and abs(length - 2737) < 1, (ta, tb, length)
    meta = p.js("document.querySelector('#a-body .meta').textContent")
    assert "iterations" in meta and "residual" in meta, meta
    print(f"statics: aerostat at x {x} z {z} m, pitch {theta} deg, alpha {alpha} deg; "
          f"tether {length} m, {ta:.0f}/{tb:.0f} N; {meta}")
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-statics.png"))

    p.js("document.getElementById('stability').click()")
    p.wait(done % "stability", "the stability panel", 30)
    verdict = p.js("document.getElementById('a-verdict').textContent")
    assert verdict == "stable", verdict
    nrows = p.js("document.querySelectorAll('#a-body tbody tr').length")
    assert nrows == 8, nrows
    re1 = number(cell(p, "1", "re"), "mode 1 real part")
    im1 = number(cell(p, "1", "im"), "mode 1 imaginary part")
    per1 = number(cell(p, "1", "period"), "mode 1 period")
    zeta1 = number(cell(p, "1", "zeta"), "mode 1 damping ratio")
    half1 = cell(p, "1", "t2")
    assert half1.startswith("half "), half1
    half1 = number(half1[5:], "mode 1 time to half")
    dof1 = cell(p, "1", "dof")
    assert -0.1 < re1 < 0 and im1 > 0, (re1, im1)
    assert abs(per1 - 2 * 3.141592653589793 / im1) < 0.01 * per1, (per1, im1)
    assert abs(half1 - 0.6931 / -re1) < 0.01 * half1, (half1, re1)
    assert 0 < zeta1 < 1 and dof1 and dof1 != "–", (zeta1, dof1)
    for i in range(2, 9):
        assert number(cell(p, str(i), "re"), f"mode {i} real part") <= re1
    print(f"stability: {verdict}; mode 1 {re1} +- {im1}i 1/s, period {per1} s, "
          f"damping {zeta1}, half in {half1} s, {dof1}")
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-stability.png"))

    # an invalid edited scenario: the API's JSON pointer and message shown to the user
    p.js("(() => { const t = document.getElementById('scenario');"
         " t.value = '{\"points\": 1}'; t.dispatchEvent(new Event('input')); })()")
    p.js("document.getElementById('statics').click()")
    p.wait(done.replace("'done'", "'error'") % "statics", "the statics error", 20)
    err = p.js("document.querySelector('#a-body .err').textContent")
    msg = p.js("document.getElementById('msg').textContent")
    assert "/lines" in err and "is required" in err and "/lines" in msg, (err, msg)
    print(f"invalid scenario: {err.splitlines()[1].strip()}")


def kpis(p):
    return p.js("Object.fromEntries([...document.querySelectorAll('#d-kpis .kpi')]"
                ".map(k => [k.dataset.k, k.querySelector('.v').textContent]))")


def near(a, b, rel, what):
    assert abs(a - b) <= rel * abs(b) + 1e-300, f"{what}: {a} vs {b}"


def drag(p, f0, f1):
    """Drags across the plot from fraction f0 to f1 of its width (a user's zoom)."""
    x, y, w, h = p.js("(() => { const o = document.querySelector('#plot .u-over');"
                      " o.scrollIntoView({block: 'center'}); const r = o.getBoundingClientRect();"
                      " return [r.left, r.top, r.width, r.height]; })()")
    y0 = y + h / 2
    p.call("Input.dispatchMouseEvent", type="mouseMoved", x=x + f0 * w, y=y0)
    p.call("Input.dispatchMouseEvent", type="mousePressed", x=x + f0 * w, y=y0, button="left",
           clickCount=1)
    for k in range(1, 6):
        p.call("Input.dispatchMouseEvent", type="mouseMoved", x=x + (f0 + (f1 - f0) * k / 5) * w,
               y=y0, button="left", buttons=1)
    p.call("Input.dispatchMouseEvent", type="mouseReleased", x=x + f1 * w, y=y0, button="left",
           clickCount=1)


def results(p, base, rid, shots):
    """Key figures of the finished lar-spherical run; several channels; zoom."""
    p.wait("!document.getElementById('d-kpis').hidden", "the key figures")
    k = kpis(p)
    res = json.load(urllib.request.urlopen(f"{base}/v1/runs/{rid}/result"))
    ctl = res["control"]
    near(number(k["E max"].split()[0], "E max"), 100 * ctl["E_max_m"], 0.01, "E max (cm)")
    near(number(k["P max"].split()[0], "P max"), ctl["P_max_W"] / 1000, 0.01, "P max (kW)")
    for w, x in ctl["winches"].items():
        near(number(k[f"{w} T max"].split()[0], w), x["tension_max_N"] / 1000, 1e-3, w)
    assert "speed" in k and "real time" in k["speed"], k
    print("key figures: " + "; ".join(f"{a} {b}" for a, b in k.items()))
    # a second channel: a second series on a second (force) axis
    p.js("document.getElementById('chanpick').open = true")
    p.js("document.querySelector('#chan-list input[data-chan=\"leash.tension_a\"]').click()")
    p.wait("document.getElementById('plot').dataset.series === '2'", "two channels plotted")
    p.js("document.getElementById('chanpick').open = false")
    full = p.js("[+plot.x0, +plot.x1]")
    x0, x1 = p.js("[+document.getElementById('plot').dataset.xmin, "
                  "+document.getElementById('plot').dataset.xmax]")
    assert abs(x0 - full[0]) < 1e-9 and abs(x1 - full[1]) < 1e-9, (x0, x1, full)
    drag(p, 0.25, 0.55)
    z = p.wait("(() => { const d = document.getElementById('plot').dataset;"
               " return +d.xmax - +d.xmin < 0.5 * (plot.x1 - plot.x0) ? [+d.xmin, +d.xmax] : null; })()",
               "the drag to zoom the time axis", 10)
    print(f"zoom: t {full[0]:.1f}-{full[1]:.1f} s -> {z[0]:.1f}-{z[1]:.1f} s")
    assert full[0] < z[0] < z[1] < full[1], (z, full)
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-zoomed.png"))
    p.js("document.getElementById('zoom-reset').click()")
    p.wait("Math.abs(+document.getElementById('plot').dataset.xmax - plot.x1) < 1e-9 && "
           "Math.abs(+document.getElementById('plot').dataset.xmin - plot.x0) < 1e-9", "reset zoom", 10)
    # the PSD view of the same two channels, then back to the time history
    p.js("document.getElementById('psd-toggle').click()")
    p.wait("document.getElementById('plot').dataset.view === 'psd' && "
           "document.getElementById('plot').dataset.series === '2'", "the PSD view", 20)
    readout = p.js("document.getElementById('readout').textContent")
    assert "Welch PSD" in readout and "Hz" in readout, readout
    print(f"psd: {readout}")
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-psd.png"))
    p.js("document.getElementById('psd-toggle').click()")
    p.wait("document.getElementById('plot').dataset.view === 'time'", "the time history again", 20)


def submit_text(p, text):
    p.js("(() => { const t = document.getElementById('scenario'); t.value = %s;"
         " t.dispatchEvent(new Event('input')); })()" % json.dumps(text))
    before = p.js("(document.querySelector('#runs li.sel') || {}).dataset?.id || ''")
    p.js("document.getElementById('submit').click()")
    return p.wait("(() => { const id = (document.querySelector('#runs li.sel') || {}).dataset?.id;"
                  f" return id && id !== {json.dumps(before)} ? id : null; }})()", "the new run selected")


def rerun(p, base, rid, shots):
    """Edit and rerun: the exact scenario comes back, the edited one runs; both overlaid."""
    p.js("document.getElementById('d-rerun').click()")
    text = p.wait("(() => { const t = document.getElementById('scenario').value;"
                  " return t.includes('\"points\"') ? t : null; })()", "the scenario in the editor", 10)
    sent = urllib.request.urlopen(f"{base}/v1/runs/{rid}/scenario").read()
    assert json.loads(sent) == json.loads(text), "the editor holds another scenario"
    with open("api/examples/lar-spherical.json", "rb") as f:
        assert f.read() == sent, "GET /scenario is not the submitted bytes"
    doc = json.loads(text)
    doc["name"] = "lar-spherical-rerun"
    doc["simulation"]["duration_s"] = 60
    rid2 = submit_text(p, json.dumps(doc, indent=2))
    p.wait("document.getElementById('d-status').textContent === 'succeeded'", "the rerun to succeed")
    got = json.loads(urllib.request.urlopen(f"{base}/v1/runs/{rid2}/scenario").read())
    assert got["name"] == "lar-spherical-rerun" and got["simulation"]["duration_s"] == 60, got
    p.wait("+document.getElementById('plot').dataset.points > 1", "the rerun's plot")
    p.js("document.getElementById('cmppick').open = true")
    p.wait(f"!!document.querySelector('#cmp-list input[data-run=\"{rid}\"]')", "the first run offered to compare", 10)
    p.js(f"document.querySelector('#cmp-list input[data-run=\"{rid}\"]').click()")
    p.wait("document.getElementById('plot').dataset.runs === '2'", "two runs on one plot", 20)
    p.js("document.getElementById('cmppick').open = false")
    xmax = p.js("+document.getElementById('plot').dataset.xmax")
    assert xmax > 250, f"the overlay's time axis should reach the first run's 300 s: {xmax}"
    nser = p.js("document.getElementById('plot').dataset.series")
    print(f"rerun {rid2} overlaid with {rid}: {nser} series")
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-compare.png"))


def in_place(p):
    """New samples update the uPlot in place (the 2 s refresh of a running run): no rebuild,
    and a zoom survives the update."""
    builds = p.js("+document.getElementById('plot').dataset.builds")
    p.js("drawPlot(false)")
    p.wait("+document.getElementById('plot').dataset.updates >= 1", "an in-place update", 10)
    drag(p, 0.3, 0.6)
    x0, x1 = p.js("[plot.u.scales.x.min, plot.u.scales.x.max]")
    p.js("drawPlot(false)")
    p.wait("+document.getElementById('plot').dataset.updates >= 2", "a second in-place update", 10)
    y0, y1 = p.js("[plot.u.scales.x.min, plot.u.scales.x.max]")
    after = p.js("+document.getElementById('plot').dataset.builds")
    assert after == builds, f"the plot was rebuilt ({builds} -> {after} builds)"
    assert abs(y0 - x0) < 1e-9 and abs(y1 - x1) < 1e-9, f"zoom lost: {x0}-{x1} -> {y0}-{y1}"
    p.js("document.getElementById('zoom-reset').click()")
    print(f"in-place update: {after} build(s), zoom {x0:.1f}-{x1:.1f} s kept")


def labels_filter_validate(p, base, rid, shots):
    """Labels in the list and the filter, editing them (PATCH), validate warnings before a run."""
    run = json.loads(urllib.request.urlopen(f"{base}/v1/runs/{rid}").read())
    assert run["labels"] == {"site": "browser", "case": "lar"}, run["labels"]
    assert run["note"] == "first run", run["note"]
    chips = p.js(f"document.querySelector('#runs li[data-id=\"{rid}\"] .chips').textContent")
    assert "site=browser" in chips and "case=lar" in chips, chips
    total = p.js("document.querySelectorAll('#runs li[data-id]').length")
    p.js("(() => { const f = document.getElementById('runfilter'); f.value = 'site:browser';"
         " f.dispatchEvent(new Event('input')); })()")
    p.wait("document.querySelectorAll('#runs li[data-id]').length === 1", "the label filter", 10)
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-labels.png"))
    p.js("(() => { const f = document.getElementById('runfilter'); f.value = 'nosuchlabel:x';"
         " f.dispatchEvent(new Event('input')); })()")
    p.wait("!!document.querySelector('#runs li.empty')", "no run for another label", 10)
    p.js("(() => { const f = document.getElementById('runfilter'); f.value = '';"
         " f.dispatchEvent(new Event('input')); })()")
    p.wait(f"document.querySelectorAll('#runs li[data-id]').length === {total}", "every run again", 10)
    # edit the labels of the first run: PATCH
    p.js(f"select({json.dumps(rid)})")
    p.wait("!!document.getElementById('d-labin')", "the label editor", 10)
    p.js("document.getElementById('d-meta').open = true")
    p.js("document.getElementById('d-labin').value = 'site:browser reviewed:yes'")
    p.js("document.getElementById('d-notein').value = 'checked in the browser'")
    p.js("document.getElementById('d-save').click()")
    p.wait("document.getElementById('d-labels').textContent.includes('reviewed=yes')", "the saved labels", 10)
    run = json.loads(urllib.request.urlopen(f"{base}/v1/runs/{rid}").read())
    assert run["labels"] == {"site": "browser", "reviewed": "yes"}, run["labels"]
    assert run["note"] == "checked in the browser", run["note"]
    assert p.js("!!document.querySelector('#d-report[href$=\"/report\"]')"), "no report link"
    # validate warnings, shown before any run starts
    with open("api/examples/lar-spherical.json") as f:
        doc = json.load(f)
    doc["simulation"]["dt_s"] = 0.05
    doc["simulation"]["initial"] = "as_given"
    p.js("(() => { const t = document.getElementById('scenario'); t.value = %s;"
         " t.dispatchEvent(new Event('input')); })()" % json.dumps(json.dumps(doc, indent=2)))
    n_before = p.js("document.querySelectorAll('#runs li[data-id]').length")
    p.js("document.getElementById('validate').click()")
    p.wait("!document.getElementById('vwarn').hidden", "the validate warnings", 10)
    w = p.js("document.getElementById('vwarn').textContent")
    assert "dt-above-estimate" in w and "slack-at-start" in w, w
    assert p.js("document.querySelectorAll('#runs li[data-id]').length") == n_before, "validate ran it"
    print(f"validate warnings: {w.strip()[:160]}")
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-validate-warnings.png"))
    p.js("(() => { const t = document.getElementById('scenario'); t.value = '';"
         " t.dispatchEvent(new Event('input')); })()")


FAIL_SCENARIO = {
    "name": "diverges",
    "points": [{"name": "ground", "kind": "fixed", "position_m": [0, 0, 0]},
               {"name": "balloon", "kind": "free", "position_m": [0, 0, 100], "mass_kg": 50,
                "role": "aerostat", "body": {"diameter_m": 6, "net_buoyancy_N": 600}}],
    "lines": [{"name": "tether", "from": "ground", "to": "balloon", "length_m": 100}],
    "environment": {"wind": {"profile": "power", "speed_m_s": 5, "direction_deg": 0}},
    "simulation": {"duration_s": 10, "dt_s": 0.5, "output_dt_s": 0.5, "initial": "as_given"},
}


def failures(p, shots):
    """A diverging run's error card; a run's warnings banner."""
    submit_text(p, json.dumps(FAIL_SCENARIO))
    p.wait("document.getElementById('d-status').textContent === 'failed'", "the run to fail")
    p.wait("!document.getElementById('d-error').hidden", "the error card", 10)
    card = p.js("Object.fromEntries([...document.querySelectorAll('#d-error dd')]"
                ".map(d => [d.dataset.k, d.textContent]))")
    print(f"error card: {card}")
    assert card.get("code") == "diverged", card
    # the step guard (sim/stepguard.h) stops it at t = 0 naming the line; the overflow check
    # would name the node that ran away
    assert "balloon" in card.get("where", "") or "tether" in card.get("where", ""), card
    # the guard fails at t = 0 (the error then carries no time)
    assert card.get("time", "").startswith("t = ") or "largest stable dt" in card.get("hint", ""), card
    assert "dt_s" in card.get("hint", ""), card
    if shots:
        p.screenshot(os.path.join(shots, "dashboard-failed.png"))
    slack = dict(FAIL_SCENARIO, name="slack-at-start")
    slack["lines"] = [dict(FAIL_SCENARIO["lines"][0], length_m=110)]
    slack["simulation"] = {"duration_s": 10, "dt_s": 0.001, "initial": "as_given"}
    submit_text(p, json.dumps(slack))
    p.wait("document.getElementById('d-status').textContent === 'succeeded'", "the slack run")
    p.wait("!document.getElementById('d-warn').hidden", "the warnings banner", 10)
    warn = p.js("document.getElementById('d-warn').textContent")
    assert "slack" in warn, warn
    print(f"warnings banner: {warn.strip()}")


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
        p.call("Emulation.setDeviceMetricsOverride", width=1280, height=900, deviceScaleFactor=1,
               mobile=False)
        p.call("Page.navigate", url=base + "/")
        n = p.wait("document.getElementById('examples') && "
                   "+document.getElementById('examples').dataset.count", "the example list")
        opts = p.js("[...document.querySelectorAll('#examples option')].map(o => o.value)")
        print(f"examples listed: {', '.join(opts)}")
        assert n >= 1 and "lar-spherical" in opts, opts
        assert p.js("document.getElementById('examples').value") == "lar-spherical"
        if shots:
            p.screenshot(os.path.join(shots, "dashboard-start.png"))

        p.js("document.getElementById('newlabels').value = 'site:browser case:lar'")
        p.js("document.getElementById('newnote').value = 'first run'")
        p.js("document.getElementById('submit').click()")
        rid = p.wait("(document.querySelector('#runs li.sel') || {}).dataset?.id",
                     "the submitted run selected in the list")
        p.js("document.getElementById('newlabels').value = ''")
        p.js("document.getElementById('newnote').value = ''")
        print(f"submitted run {rid}")
        p.wait("!!document.querySelector('#fig-system img')", "a first rendered view", 30)
        if shots and p.js("document.getElementById('d-status').textContent") == "running":
            p.screenshot(os.path.join(shots, "dashboard-running.png"))
        # a ceiling, not a wait: 300 s of LAR take over 60 s under ASan on a loaded machine
        p.wait("document.getElementById('d-status').textContent === 'succeeded'",
               "the run to succeed", 300)
        p.wait("document.getElementById('d-imgt').textContent === 'end of run'",
               "the final images to be requested")
        srcs = p.wait(
            "(() => { const v = ['system','profile','track','attitude'];"
            "  const im = v.map(x => document.querySelector('#fig-' + x + ' img'));"
            "  if (im.some(i => !i || !i.complete || i.naturalWidth === 0)) return null;"
            "  if (im.some(i => /[?&]t=/.test(i.src))) return null;"
            "  return im.map(i => i.src + ' ' + i.naturalWidth + 'x' + i.naturalHeight); })()",
            "the four final views loaded")
        for v, s in zip(["system", "profile", "track", "attitude"], srcs):
            assert f"/v1/runs/{rid}/render/{v}.png" in s, s
            assert s.endswith(" 800x450"), s
            print(f"  {v}: {s.split(base)[-1]}")
        pts = p.wait("+document.getElementById('plot').dataset.points > 1 && "
                     "+document.getElementById('plot').dataset.points", "the channel plot")
        chan = p.js("[...plot.chans].join(',')")
        print(f"plot of {chan}: {pts} samples")
        if shots:
            p.screenshot(os.path.join(shots, "dashboard-finished.png"))
        results(p, base, rid, shots)
        in_place(p)
        rerun(p, base, rid, shots)
        labels_filter_validate(p, base, rid, shots)
        failures(p, shots)
        analyses(p, shots)
        print(f"dashboard browser test passed in {time.time() - t_start:.1f} s")
        return 0
    except AssertionError as e:
        print(f"dashboard.py: FAILED: {e}", file=sys.stderr)
        return 1
    finally:
        proc.kill()
        proc.wait()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
