#!/usr/bin/env python3
"""Lint the deployment files without a container engine or a cluster.

  python3 tools/lint_deploy.py [--root DIR]   check deploy/compose.yaml, deploy/nginx.conf
                                              and deploy/k8s/*.yaml; exit 1 on a problem
  python3 tools/lint_deploy.py --self-test    break the files in known ways and check that
                                              every break is reported

What is checked (a structural schema of the fields these files use, plus the references
between objects that kubectl and docker would only find at apply time):
  Kubernetes: apiVersion per kind, DNS-1123 names, known top-level keys; workloads have
  replicas, a selector that matches the pod template's labels, containers with an image,
  resource requests (cpu, memory), readiness and liveness probes whose named ports exist,
  volume mounts of declared volumes, secret references with a name and key (the secret is
  created as the header comments say); a Service selects a workload and its named
  targetPort exists; a PodDisruptionBudget selects a workload and leaves room to evict one
  pod; a StatefulSet's serviceName is a Service in the files.
  Compose: known top-level keys, services with an image or a build, depends_on naming
  services, named volumes and secrets declared, bind-mounted files present; the service
  gets a postgres:// store and waits for the database; nginx proxies to a compose service
  on its port with buffering off (event streams).
Needs python3-yaml (Debian), which the Makefile's FILES list installs.
"""
import copy
import os
import re
import sys

import yaml

API = {"Deployment": "apps/v1", "StatefulSet": "apps/v1", "Service": "v1",
       "PodDisruptionBudget": "policy/v1", "Secret": "v1", "ConfigMap": "v1",
       "PersistentVolumeClaim": "v1"}
TOP = {"apiVersion", "kind", "metadata", "spec", "data", "stringData", "type"}
DNS = re.compile(r"^[a-z0-9]([-a-z0-9]{0,61}[a-z0-9])?$")
COMPOSE_TOP = {"name", "services", "volumes", "secrets", "networks", "configs"}
SERVICE_KEYS = {"image", "build", "deploy", "environment", "depends_on", "secrets", "tmpfs",
                "command", "restart", "stop_grace_period", "healthcheck", "ports", "volumes",
                "entrypoint", "networks", "user", "working_dir", "labels", "env_file"}


def lint_k8s(docs, header):
    errs = []
    workloads, services = [], {}
    for path, d in docs:
        where = "%s: %s/%s" % (path, d.get("kind", "?"), d.get("metadata", {}).get("name", "?"))
        kind = d.get("kind")
        if kind not in API:
            errs.append("%s: unknown kind %r" % (where, kind))
            continue
        if d.get("apiVersion") != API[kind]:
            errs.append("%s: apiVersion %r, want %r" % (where, d.get("apiVersion"), API[kind]))
        extra = set(d) - TOP
        if extra:
            errs.append("%s: unknown top-level keys %s" % (where, sorted(extra)))
        name = d.get("metadata", {}).get("name", "")
        if not DNS.match(str(name)):
            errs.append("%s: metadata.name %r is not a DNS-1123 label" % (where, name))
        if kind in ("Deployment", "StatefulSet"):
            workloads.append((where, d))
        if kind == "Service":
            services[name] = (where, d)
    secrets = set(re.findall(r"create secret generic ([a-z0-9-]+)", header))
    secrets |= {d["metadata"]["name"] for _, d in docs if d.get("kind") == "Secret"}
    labels_of = []
    for where, d in workloads:
        spec = d.get("spec", {})
        if not isinstance(spec.get("replicas"), int) or spec["replicas"] < 1:
            errs.append("%s: spec.replicas must be an integer >= 1" % where)
        sel = spec.get("selector", {}).get("matchLabels") or {}
        tmpl = spec.get("template", {})
        tl = tmpl.get("metadata", {}).get("labels") or {}
        if not sel or any(tl.get(k) != v for k, v in sel.items()):
            errs.append("%s: selector %s does not match the template labels %s" % (where, sel, tl))
        labels_of.append((where, d, tl))
        pod = tmpl.get("spec", {})
        vols = {v.get("name") for v in pod.get("volumes", [])}
        vols |= {c.get("metadata", {}).get("name") for c in spec.get("volumeClaimTemplates", [])}
        cs = pod.get("containers") or []
        if not cs:
            errs.append("%s: no containers" % where)
        for c in cs:
            cw = "%s container %s" % (where, c.get("name"))
            if not c.get("image"):
                errs.append("%s: no image" % cw)
            req = (c.get("resources") or {}).get("requests") or {}
            if "cpu" not in req or "memory" not in req:
                errs.append("%s: resources.requests needs cpu and memory" % cw)
            ports = {p.get("name") for p in c.get("ports", [])}
            for probe in ("readinessProbe", "livenessProbe"):
                p = c.get(probe)
                if not p:
                    errs.append("%s: no %s" % (cw, probe))
                    continue
                h = p.get("httpGet") or p.get("tcpSocket")
                if not (h or p.get("exec")):
                    errs.append("%s: %s has no httpGet, tcpSocket or exec" % (cw, probe))
                if h and isinstance(h.get("port"), str) and h["port"] not in ports:
                    errs.append("%s: %s port %r is not a container port" % (cw, probe, h["port"]))
            for m in c.get("volumeMounts", []):
                if m.get("name") not in vols:
                    errs.append("%s: volume mount %r of no volume" % (cw, m.get("name")))
            for e in c.get("env", []):
                ref = (e.get("valueFrom") or {}).get("secretKeyRef")
                if ref is not None:
                    if not ref.get("name") or not ref.get("key"):
                        errs.append("%s: env %s: secretKeyRef needs name and key" % (cw, e.get("name")))
                    elif ref["name"] not in secrets:
                        errs.append("%s: env %s: secret %r is neither defined nor created in the "
                                    "header" % (cw, e.get("name"), ref["name"]))
        for v in pod.get("volumes", []):
            s = (v.get("secret") or {}).get("secretName")
            if s and s not in secrets:
                errs.append("%s: volume %s: secret %r is neither defined nor created in the header"
                            % (where, v.get("name"), s))
        if d["kind"] == "StatefulSet" and spec.get("serviceName") not in services:
            errs.append("%s: serviceName %r is not a Service here" % (where, spec.get("serviceName")))

    def selected(sel):
        return [(w, d) for w, d, tl in labels_of if sel and all(tl.get(k) == v for k, v in sel.items())]

    for name, (where, d) in services.items():
        sel = d.get("spec", {}).get("selector") or {}
        hit = selected(sel)
        if not hit:
            errs.append("%s: selector %s selects no workload" % (where, sel))
        for p in d.get("spec", {}).get("ports", []):
            tp = p.get("targetPort")
            if isinstance(tp, str) and hit:
                names = {cp.get("name") for _, w in hit
                         for c in w["spec"]["template"]["spec"].get("containers", [])
                         for cp in c.get("ports", [])}
                if tp not in names:
                    errs.append("%s: targetPort %r is no container port of %s" % (where, tp, name))
    for path, d in docs:
        if d.get("kind") != "PodDisruptionBudget":
            continue
        where = "%s: PodDisruptionBudget/%s" % (path, d["metadata"]["name"])
        spec = d.get("spec", {})
        hit = selected(spec.get("selector", {}).get("matchLabels") or {})
        if not hit:
            errs.append("%s: selects no workload" % where)
        for _, w in hit:
            ma = spec.get("minAvailable")
            if isinstance(ma, int) and ma >= w["spec"].get("replicas", 1):
                errs.append("%s: minAvailable %d >= replicas %d: no pod could ever be evicted"
                            % (where, ma, w["spec"]["replicas"]))
    return errs


def lint_compose(c, root):
    errs = []
    where = "deploy/compose.yaml"
    extra = set(c) - COMPOSE_TOP
    if extra:
        errs.append("%s: unknown top-level keys %s" % (where, sorted(extra)))
    services = c.get("services") or {}
    vols = set((c.get("volumes") or {}).keys())
    secrets = set((c.get("secrets") or {}).keys())
    for name, s in services.items():
        sw = "%s: service %s" % (where, name)
        extra = set(s) - SERVICE_KEYS
        if extra:
            errs.append("%s: unknown keys %s" % (sw, sorted(extra)))
        if not s.get("image") and not s.get("build"):
            errs.append("%s: neither image nor build" % sw)
        deps = s.get("depends_on") or []
        for dep in (deps if isinstance(deps, list) else deps.keys()):
            if dep not in services:
                errs.append("%s: depends_on %r is no service" % (sw, dep))
        for sec in s.get("secrets", []):
            if (sec if isinstance(sec, str) else sec.get("source")) not in secrets:
                errs.append("%s: secret %r not declared" % (sw, sec))
        for v in s.get("volumes", []):
            src = v.split(":")[0] if isinstance(v, str) else v.get("source", "")
            if src.startswith(".") or src.startswith("/"):
                if src.startswith(".") and not os.path.exists(os.path.join(root, "deploy", src)):
                    errs.append("%s: bind-mounted %s does not exist" % (sw, src))
            elif src not in vols:
                errs.append("%s: volume %r not declared" % (sw, src))
    app = services.get("aerotether")
    if not app:
        errs.append("%s: no aerotether service" % where)
    else:
        env = app.get("environment") or {}
        store = env.get("AEROTETHER_STORE", "") if isinstance(env, dict) else ""
        if not re.match(r"^postgres(ql)?://", store):
            errs.append("%s: aerotether has no postgres:// AEROTETHER_STORE" % where)
        else:
            host = re.sub(r"^postgres(ql)?://([^@]*@)?", "", store).split(":")[0].split("/")[0]
            deps = app.get("depends_on") or {}
            if host not in services or host not in deps:
                errs.append("%s: the store host %r is not a service aerotether depends on"
                            % (where, host))
    return errs


def lint_nginx(text, compose):
    errs = []
    services = (compose.get("services") or {})
    targets = re.findall(r"set \$\w+ ([\w.-]+);", text) + re.findall(
        r"proxy_pass http://([\w.-]+):(\d+)", text)
    hosts = [t for t in targets if isinstance(t, str)]
    m = re.search(r"proxy_pass http://(\$?[\w.-]+):(\d+)", text)
    if not m:
        errs.append("deploy/nginx.conf: no proxy_pass http://HOST:PORT")
    else:
        host = m.group(1)
        if host.startswith("$"):
            host = hosts[0] if hosts else host
        if host not in services:
            errs.append("deploy/nginx.conf: proxies to %r, not a compose service" % host)
        if m.group(2) != "8080":
            errs.append("deploy/nginx.conf: proxies to port %s; the service listens on 8080"
                        % m.group(2))
    if not re.search(r"proxy_buffering\s+off", text):
        errs.append("deploy/nginx.conf: proxy_buffering must be off (event streams)")
    if not re.search(r"proxy_read_timeout\s+\d+[hm]", text):
        errs.append("deploy/nginx.conf: proxy_read_timeout too short for event streams")
    return errs


def load(root):
    k8s = []
    header = ""
    kdir = os.path.join(root, "deploy", "k8s")
    for f in sorted(os.listdir(kdir)):
        if f.endswith(".yaml"):
            p = os.path.join(kdir, f)
            text = open(p).read()
            header += text
            k8s += [("deploy/k8s/" + f, d) for d in yaml.safe_load_all(text) if d]
    compose = yaml.safe_load(open(os.path.join(root, "deploy", "compose.yaml")))
    nginx = open(os.path.join(root, "deploy", "nginx.conf")).read()
    return k8s, header, compose, nginx


def lint(k8s, header, compose, nginx, root):
    return lint_k8s(k8s, header) + lint_compose(compose, root) + lint_nginx(nginx, compose)


def find(docs, kind, name=None):
    for _, d in docs:
        if d.get("kind") == kind and (name is None or d["metadata"]["name"] == name):
            return d
    raise KeyError(kind)


def self_test(root):
    base = load(root)
    assert not lint(*base, root), "the real files must pass"

    def app(k):
        return find(k, "Deployment")["spec"]["template"]["spec"]["containers"][0]

    breaks = {
        "selector mismatch": lambda k, h, c, n: find(k, "Deployment")["spec"]["selector"]
        ["matchLabels"].update(app="other"),
        "no readiness probe": lambda k, h, c, n: app(k).pop("readinessProbe"),
        "probe port unknown": lambda k, h, c, n: app(k)["livenessProbe"]["httpGet"].update(port="web"),
        "no cpu request": lambda k, h, c, n: app(k)["resources"]["requests"].pop("cpu"),
        "unmounted volume": lambda k, h, c, n: app(k)["volumeMounts"].append({"name": "x", "mountPath": "/x"}),
        "PDB blocks eviction": lambda k, h, c, n: find(k, "PodDisruptionBudget")["spec"].update(minAvailable=3),
        "wrong apiVersion": lambda k, h, c, n: find(k, "PodDisruptionBudget").update(apiVersion="policy/v1beta1"),
        "service selects nothing": lambda k, h, c, n: find(k, "Service", "aerotether")["spec"]["selector"].update(app="nope"),
        "statefulset service": lambda k, h, c, n: find(k, "StatefulSet")["spec"].update(serviceName="pg"),
        "unknown secret": lambda k, h, c, n: app(k)["env"][0]["valueFrom"]["secretKeyRef"].update(name="db2"),
        "compose depends_on": lambda k, h, c, n: c["services"]["nginx"].update(depends_on=["web"]),
        "compose volume": lambda k, h, c, n: c["services"]["postgres"].update(volumes=["data:/x"]),
        "compose store": lambda k, h, c, n: c["services"]["aerotether"]["environment"].update(AEROTETHER_STORE="./data"),
        "compose typo key": lambda k, h, c, n: c["services"]["aerotether"].update(enviroment={}),
    }
    failed = 0
    for name, brk in breaks.items():
        k, h, c, n = copy.deepcopy(base)
        brk(k, h, c, n)
        errs = lint(k, h, c, n, root)
        print("  %-24s %s" % (name, ("caught: " + errs[0]) if errs else "NOT CAUGHT"))
        failed += not errs
    for name, text in {"nginx buffering": base[3].replace("proxy_buffering off", "proxy_buffering on"),
                       "nginx upstream": base[3].replace("set $replicas aerotether", "set $replicas api")}.items():
        errs = lint(base[0], base[1], base[2], text, root)
        print("  %-24s %s" % (name, ("caught: " + errs[0]) if errs else "NOT CAUGHT"))
        failed += not errs
    return failed


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    if "--root" in sys.argv:
        root = sys.argv[sys.argv.index("--root") + 1]
    if "--self-test" in sys.argv:
        failed = self_test(root)
        print("lint_deploy self-test: %s" % ("ok" if not failed else "%d breaks not caught" % failed))
        return 1 if failed else 0
    k8s, header, compose, nginx = load(root)
    errs = lint(k8s, header, compose, nginx, root)
    for e in errs:
        print(e)
    print("lint_deploy: %d k8s objects, %d compose services: %s"
          % (len(k8s), len(compose.get("services", {})), "ok" if not errs else "%d problems" % len(errs)))
    return 1 if errs else 0


if __name__ == "__main__":
    sys.exit(main())
