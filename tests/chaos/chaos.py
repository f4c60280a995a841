#!/usr/bin/env python3
"""tests/chaos/chaos.py BIN - the service under attack and faults (issue 13), on loopback.

Starts `BIN serve` on a free port with its own data directory and runs, one after the
other, each bounded in count and time:
  kill9-runs     kill -9 while runs are running, restart, let them finish
  kill9-statics  kill -9 during synchronous statics requests, restart
  disk-full      --data on a 16 MiB tmpfs (root only; skipped otherwise) filled by
                 trajectories, then space freed: runs must end, /readyz must recover
  slowloris      1100 connections from 127.0.0.2-6 trickling a header byte every 2 s
  analysis-flood 8 synchronous statics of a 400-element tether, 0.3 s apart
  429-flood      8 clients submitting as fast as they are answered for 8 s (queue 8)
  big-bodies     16 clients each sending three bodies just under 4 MiB of 2 million numbers
`chaos.py BIN --only PHASE` runs one phase (with its own RSS peak), e.g. to compare binaries.
During each, a prober GETs /healthz every 50 ms from a process of its own; availability =
probes answered 200 within 100 ms. The flood clients run at nice 10 (they share this
machine's two cores with the server, which a remote attacker would not). At the end every accepted run is looked up: lost = 404, stuck = not finished.
Prints one line per phase and a summary; exit status 1 when a run is lost or stuck or an
attack's availability is under 99 %.
"""
import http.client
import json
import multiprocessing
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

BIN = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "build/aerotether")
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
LOG_DIR = tempfile.gettempdir()  # set to the run's directory by main()


def scenario(name, duration_s, elements=5, output_dt=0.1):
    return json.dumps({
        "name": name,
        "points": [
            {"name": "anchor", "kind": "fixed", "position_m": [0, 0, 0]},
            {"name": "balloon", "kind": "free", "position_m": [10, 0, 99], "mass_kg": 20,
             "body": {"diameter_m": 3, "drag": "sphere_reynolds", "net_buoyancy_N": 800}}],
        "lines": [{"name": "tether", "from": "anchor", "to": "balloon", "length_m": 100,
                   "elements": elements,
                   "material": {"diameter_m": 0.0185, "youngs_modulus_Pa": 3.74e10,
                                "density_kg_m3": 840, "cd_normal": 1.2,
                                "damping_ratio": 0.017}}],
        "environment": {"wind": {"profile": "power", "speed_m_s": 5,
                                 "reference_height_m": 100, "exponent": 0.19,
                                 "direction_deg": 0}},
        "simulation": {"duration_s": duration_s, "dt_s": 0.001, "output_dt_s": output_dt,
                       "integrator": "rk4", "initial": "as_given"}}).encode()


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


class Server:
    def __init__(self, data, extra=()):
        self.data, self.extra, self.port, self.proc, self.rss_peak_kb = data, list(extra), 0, None, 0
        # between a kill -9 and the restart's first /healthz; shared with the prober process
        self.down = multiprocessing.Value("b", 0, lock=False)
        self.killed_at = multiprocessing.Value("d", 0.0, lock=False)
        self.restarts_s = []   # kill -9 to healthy again, per restart

    def start(self):
        self.port = self.port or free_port()
        self.log = open(os.path.join(LOG_DIR, "server.log"), "a")  # never on the tmpfs
        self.proc = subprocess.Popen(
            [BIN, "serve", "--port", str(self.port), "--data", self.data, "--workers", "2",
             "--queue", "8", "--api-dir", os.path.join(ROOT, "api"),
             "--static-dir", os.path.join(ROOT, "static"), "--log-level", "warn"] + self.extra,
            stdout=self.log, stderr=self.log)
        t0 = time.time()
        while time.time() - t0 < 30:
            if request("GET", "/healthz", port=self.port, timeout=0.5)[0] == 200:
                if self.down.value:
                    self.restarts_s.append(time.time() - self.killed_at.value)
                    self.down.value = 0
                return
            time.sleep(0.05)
        raise RuntimeError("the server did not start (see server.log)")

    def sample_rss(self):
        try:
            with open("/proc/%d/status" % self.proc.pid) as f:
                for line in f:
                    if line.startswith("VmHWM:"):
                        self.rss_peak_kb = max(self.rss_peak_kb, int(line.split()[1]))
        except OSError:
            pass

    def kill9(self):
        self.sample_rss()
        self.killed_at.value, self.down.value = time.time(), 1
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()

    def stop(self):
        self.sample_rss()
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            print("  SIGTERM ignored for 60 s: killed")
            self.proc.kill()
            self.proc.wait()


def request(method, path, body=None, port=0, timeout=10.0, headers=None):
    """(status, body bytes, headers dict); status 0 when no answer."""
    h = {"Content-Type": "application/json"} if body is not None else {}
    h.update(headers or {})
    try:
        c = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
        c.request(method, path, body=body, headers=h)
        r = c.getresponse()
        data = r.read()
        c.close()
        return r.status, data, dict(r.getheaders())
    except (OSError, http.client.HTTPException):
        return 0, b"", {}


def probe_loop(port, down, killed_at, stop, out):
    """The prober's process: GET /healthz every 50 ms until stop is set; out = [sent, ok,
    worst s]. A process of its own, so that the attack's client threads (and their GIL)
    do not delay the probes."""
    sent = ok = 0
    worst = 0.0
    while not stop.is_set():
        t0 = time.time()
        if down.value:
            time.sleep(0.05)
            continue
        code = request("GET", "/healthz", port=port, timeout=1.0)[0]
        dt = time.time() - t0
        if down.value or time.time() - killed_at.value < dt + 0.01:
            continue  # the kill -9 came during this probe
        sent += 1
        ok += code == 200 and dt <= 0.1
        worst = max(worst, dt)
        out[0], out[1], out[2] = sent, ok, worst
        time.sleep(max(0.0, 0.05 - dt))


class Prober:
    """GET /healthz every 50 ms (in a process of its own); counts answers within 100 ms.
    Probes sent while the process is down (between a kill -9 and its restart answering) do
    not count: the attack is measured while the server is up, the restart time is reported
    apart. A thread samples the server's RSS meanwhile."""

    def __init__(self, srv):
        self.srv = srv
        self.stop = multiprocessing.Event()
        self.out = multiprocessing.Array("d", 3, lock=False)
        self.proc = multiprocessing.Process(
            target=probe_loop, args=(srv.port, srv.down, srv.killed_at, self.stop, self.out),
            daemon=True)
        self.rss = threading.Thread(target=self.sample, daemon=True)

    def sample(self):
        while not self.stop.is_set():
            self.srv.sample_rss()
            time.sleep(0.1)

    def start(self):
        self.proc.start()
        self.rss.start()

    def result(self):
        self.stop.set()
        self.proc.join(10)
        self.rss.join()
        self.sent, self.ok, self.worst = int(self.out[0]), int(self.out[1]), self.out[2]
        return 100.0 * self.ok / max(1, self.sent)


accepted = []  # ids of every run the server accepted (202)
report = []    # (phase, availability %, note)


def submit(srv, body, timeout=10.0):
    code, data, hdr = request("POST", "/v1/runs", body, port=srv.port, timeout=timeout)
    if code == 202:
        accepted.append(json.loads(data)["id"])
    return code, hdr


def attacker():
    """Lowers the calling thread's CPU priority (nice 10; Linux nices threads one by one):
    the attack's clients share this machine's cores with the server, which an attacker
    elsewhere would not; the prober and the server keep theirs."""
    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
    except (AttributeError, OSError):
        pass


def answer(res):
    """"code" or "code type" (the problem's type, without its urn prefix)."""
    code, data, _ = res
    try:
        kind = json.loads(data).get("type", "").rsplit(":", 1)[-1]
    except (ValueError, AttributeError):
        kind = ""
    return ("%d %s" % (code, kind)).strip()


def status(srv, rid):
    code, data, _ = request("GET", "/v1/runs/" + rid, port=srv.port)
    return json.loads(data)["status"] if code == 200 else ("lost" if code == 404 else "?")


def attack(name, srv, fn):
    p = Prober(srv)
    p.start()
    t0 = time.time()
    note = fn()
    avail = p.result()
    report.append((name, avail, "%d probes, worst %.3f s, %.1f s; %s" %
                   (p.sent, p.worst, time.time() - t0, note)))
    print("  %-15s health %6.2f %% within 100 ms (%s)" % (name, avail, report[-1][2]),
          flush=True)


def wait_healthy(srv, limit_s=120):
    t0 = time.time()
    while time.time() - t0 < limit_s:
        if request("GET", "/healthz", port=srv.port, timeout=0.5)[0] == 200:
            return True
        time.sleep(0.1)
    return False


def phase_kill9_runs(srv):
    def fn():
        for i in range(6):
            submit(srv, scenario("chaos-kill9-%d" % i, 300.0))
        time.sleep(1.5)
        running = sum(status(srv, r) == "running" for r in accepted[-6:])
        srv.kill9()
        srv.start()
        return "%d running at the kill -9, restarted in %.2f s" % (running, srv.restarts_s[-1])
    attack("kill9-runs", srv, fn)


def phase_kill9_statics(srv):
    def fn():
        body = scenario("chaos-statics", 1.0, elements=300)
        threads = [threading.Thread(target=request, args=("POST", "/v1/statics", body),
                                    kwargs={"port": srv.port, "timeout": 5}, daemon=True)
                   for _ in range(2)]
        for t in threads:
            t.start()
        time.sleep(1.0)
        srv.kill9()
        srv.start()
        return "killed during 2 statics of 300 elements, restarted in %.2f s" % srv.restarts_s[-1]
    attack("kill9-statics", srv, fn)


def fill(path, limit_bytes=None):
    """Writes zeros to path until the disk is full (or limit_bytes); returns the bytes."""
    n = 0
    with open(path, "wb") as f:
        try:
            while limit_bytes is None or n < limit_bytes:
                f.write(b"\0" * 65536)
                f.flush()
                n += 65536
        except OSError:
            pass
    return n


def phase_disk_full(tmp):
    """A 16 MiB tmpfs with 7 MiB taken by a filler: two runs (one per worker, so that no
    queued run fills the disk again once it is freed) writing a trajectory at 1 kHz fill
    the rest; the storage must turn faulty (runs fail "storage", /readyz 503,
    submissions 503); deleting the filler must bring it back (ready, runs accepted and
    finished) without a restart."""
    mnt = os.path.join(tmp, "small")
    os.makedirs(mnt)
    if os.geteuid() != 0 or subprocess.call(
            ["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", mnt],
            stderr=subprocess.DEVNULL) != 0:
        report.append(("disk-full", None, "skipped: cannot mount a tmpfs (needs root)"))
        print("  disk-full       skipped (cannot mount a tmpfs)")
        return
    srv = Server(os.path.join(mnt, "data"), ["--min-free-mb", "1", "--log-level", "info"])
    first = len(accepted)  # this phase's runs live on the tmpfs server only
    finals = []
    try:
        srv.start()
        filler = os.path.join(mnt, "filler")
        fill(filler, 7 << 20)

        def fn():
            codes = [submit(srv, scenario("chaos-disk-%d" % i, 60.0, elements=20,
                                          output_dt=0.001))[0] for i in range(2)]
            t0 = time.time()
            while time.time() - t0 < 30 and request("GET", "/readyz", port=srv.port)[0] == 200:
                time.sleep(0.2)
            t_fault = time.time() - t0
            ready_during = request("GET", "/readyz", port=srv.port)[0]
            late = submit(srv, scenario("chaos-disk-late", 1.0))[0]
            for r in accepted[first:]:  # the runs of the fault: none may stay running
                t1 = time.time()
                while time.time() - t1 < 30 and status(srv, r) == "running":
                    time.sleep(0.2)
            os.unlink(filler)
            t1 = time.time()
            while time.time() - t1 < 30 and request("GET", "/readyz", port=srv.port)[0] != 200:
                time.sleep(0.2)
            t_ready = time.time() - t1
            ready_after = request("GET", "/readyz", port=srv.port)[0]
            after = submit(srv, scenario("chaos-disk-after", 1.0))[0]
            for r in accepted[first:]:
                t1 = time.time()
                while time.time() - t1 < 30 and status(srv, r) in ("queued", "running"):
                    time.sleep(0.2)
            return ("submits %s, faulty after %.1f s, /readyz %d when full, submit on a full "
                    "disk %d, /readyz %d %.1f s after freeing, submit after %d" %
                    (codes, t_fault, ready_during, late, ready_after, t_ready, after))
        attack("disk-full", srv, fn)
        finals = [status(srv, r) for r in accepted[first:]]
        report[-1] = (report[-1][0], report[-1][1], report[-1][2] + "; states " + ",".join(finals))
        print("    states after recovery: %s" % ",".join(finals))
        srv.stop()
    finally:
        subprocess.call(["umount", "-l", mnt], stderr=subprocess.DEVNULL)
    # the runs of the tmpfs are gone with it: judge them here, not at the end
    for r, st in zip(accepted[first:], finals):
        if st in ("queued", "running", "lost", "?"):
            stuck_disk.append(r)
    if "succeeded" not in finals[-1:]:
        disk_bad.append("the run submitted after the recovery did not succeed")
    del accepted[first:]


disk_bad = []
stuck_disk = []


def phase_slowloris(srv):
    def fn():
        socks = []
        refused = 0
        for i in range(1100):
            s = socket.socket()
            s.setblocking(True)
            s.settimeout(1.0)
            try:
                s.bind(("127.0.0.%d" % (2 + i % 5), 0))
                s.connect(("127.0.0.1", srv.port))
                s.send(b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: ")
                socks.append(s)
            except OSError:
                refused += 1
                s.close()
        t0 = time.time()
        while time.time() - t0 < 15:
            for s in list(socks):
                try:
                    s.send(b"a")
                except OSError:
                    socks.remove(s)
                    s.close()
            time.sleep(2.0)
        left = len(socks)
        for s in socks:
            s.close()
        return "%d connections opened, %d refused at once, %d still open after 15 s" % (
            1100 - refused, refused, left)
    attack("slowloris", srv, fn)


def phase_analysis_flood(srv):
    def fn():
        body = scenario("chaos-flood", 1.0, elements=400)
        res = []
        threads = []
        for _ in range(8):
            t = threading.Thread(target=lambda: (attacker(), res.append(
                answer(request("POST", "/v1/statics", body, port=srv.port, timeout=60)))),
                daemon=True)
            t.start()
            threads.append(t)
            time.sleep(0.3)
        for t in threads:
            t.join(70)
        return "answers %s" % sorted(res)
    attack("analysis-flood", srv, fn)
    wait_healthy(srv)


def phase_429_flood(srv):
    def fn():
        codes = {}
        ra = set()
        lock = threading.Lock()
        body = scenario("chaos-429", 2.0)

        t_end = time.time() + 8.0

        def client():
            attacker()
            for _ in range(1000):  # as fast as it answers, for 8 s
                if time.time() > t_end:
                    break
                code, hdr = submit(srv, body)
                with lock:
                    codes[code] = codes.get(code, 0) + 1
                    if code == 429:
                        ra.add(hdr.get("Retry-After"))
        ts = [threading.Thread(target=client, daemon=True) for _ in range(8)]
        for t in ts:
            t.start()
        for t in ts:
            t.join(120)
        return "answers %s, Retry-After values %s" % (codes, sorted(x for x in ra if x))
    attack("429-flood", srv, fn)
    # the runs it got in fill the queue: let them drain (bounded), or the next attack would
    # meet 429s instead of its own limits
    t0 = time.time()
    while time.time() - t0 < 120 and request("GET", "/readyz", port=srv.port)[0] != 200:
        time.sleep(0.5)


def phase_big_bodies(srv):
    def fn():
        # just under --max-body (4 MiB): read whole, then refused by its value count
        body = b'{"name":"big","pad":[' + b",".join([b"0"] * (2 * 1024 * 1024 - 4096)) + b"]}"
        codes = {}
        lock = threading.Lock()

        def client():
            attacker()
            for _ in range(3):
                code = request("POST", "/v1/runs", body, port=srv.port, timeout=120)[0]
                with lock:
                    codes[code] = codes.get(code, 0) + 1
        ts = [threading.Thread(target=client, daemon=True) for _ in range(16)]
        for t in ts:
            t.start()
        for t in ts:
            t.join(300)
        srv.sample_rss()
        return "%.1f MiB bodies, answers %s, server RSS peak %.0f MB" % (
            len(body) / 1048576.0, codes, srv.rss_peak_kb / 1024.0)
    attack("big-bodies", srv, fn)


PHASES = {"kill9-runs": phase_kill9_runs, "kill9-statics": phase_kill9_statics,
          "slowloris": phase_slowloris, "analysis-flood": phase_analysis_flood,
          "429-flood": phase_429_flood, "big-bodies": phase_big_bodies}


def ok_keep_logs():
    return os.environ.get("CHAOS_KEEP_LOGS") == "1"


def main():
    only = sys.argv[3] if len(sys.argv) > 3 and sys.argv[2] == "--only" else None
    if not os.access(BIN, os.X_OK):
        sys.exit("usage: chaos.py BIN (build it first: make)")
    tmp = tempfile.mkdtemp(prefix="aerotether-chaos-")
    global LOG_DIR
    LOG_DIR = tmp
    print("chaos: %s, data under %s, load %s" % (BIN, tmp, open("/proc/loadavg").read().strip()))
    srv = Server(os.path.join(tmp, "data"))
    try:
        srv.start()
        if only == "disk-full":
            phase_disk_full(tmp)
        elif only:
            PHASES[only](srv)
        else:
            phase_kill9_runs(srv)
            phase_kill9_statics(srv)
            phase_disk_full(tmp)
            phase_slowloris(srv)
            phase_analysis_flood(srv)
            phase_429_flood(srv)
            phase_big_bodies(srv)
        # every accepted run must finish: wait for the queue to drain (bounded)
        t0 = time.time()
        while time.time() - t0 < 300:
            st = [status(srv, r) for r in accepted]
            if not any(s in ("queued", "running") for s in st):
                break
            time.sleep(1.0)
        st = [status(srv, r) for r in accepted]
        srv.stop()
    finally:
        if srv.proc and srv.proc.poll() is None:
            srv.proc.kill()
    lost = st.count("lost")
    stuck = sum(s in ("queued", "running", "?") for s in st) + len(stuck_disk)
    counts = {s: st.count(s) for s in sorted(set(st))}
    print("chaos: %d runs accepted: %s" % (len(st), counts))
    print("chaos: runs lost %d, runs stuck %d, RSS peak %.1f MB" %
          (lost, stuck, srv.rss_peak_kb / 1024.0))
    bad = [(n, a) for n, a, _ in report if a is not None and a < 99.0]
    for n, a in bad:
        print("chaos: FAIL %s: health %.2f %% < 99 %%" % (n, a))
    for why in disk_bad:
        print("chaos: FAIL disk-full: %s" % why)
        bad.append(("disk-full", None))
    if srv.restarts_s:
        print("chaos: restarts after kill -9 answered /healthz in %s s" %
              ", ".join("%.2f" % t for t in srv.restarts_s))
    if ok_keep_logs():
        print("chaos: server log kept in %s/server.log" % tmp)
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    ok = lost == 0 and stuck == 0 and not bad
    print("chaos: %s" % ("PASS" if ok else "FAIL"))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
