#!/usr/bin/env python3
"""Static checks of goniobias' deployment files (no Docker engine, no cluster needed).

Usage: check_deploy.py [--root DIR] CHECK [options]
  dockerfile            deploy/docker/Dockerfile builds with the README's scripts, as non-root,
                        with a HEALTHCHECK, the documented ENTRYPOINT/CMD and existing CMake options
  configs               every deploy/config/*.json parses; its dds.participant_profile (and every
                        --profile in compose/k8s) names a participant profile of deploy/qos/*.xml
  compose               deploy/compose/compose.yaml: services, discovery wiring, read-only, tmpfs,
                        healthchecks, bind sources exist, no accidental "$" interpolation
  k8s                   deploy/k8s/*.yaml are plausible Kubernetes objects: apiVersion/kind/name,
                        selectors match, probes, resources, securityContext, volumes, $(VAR) refs,
                        StatefulSet replicas == --shard-count
  configmap [--write]   deploy/k8s/configmap.yaml holds exactly deploy/config/goniobias-k8s.json
                        and deploy/qos/goniobias_qos.xml (--write regenerates it)
  service-args --exe E  every `serve` invocation of the Dockerfile, compose and k8s files, with
                        their mounted files mapped to the repository's, is accepted by
                        `E serve ... --print-config` (parses and validates, starts no DDS)
  runtime-deps --exe E  every shared library E links comes from a package in the dependency
                        closure of runtime_pkgs in scripts/install-deps.sh

Exit status: 0 ok, 1 problems (all listed), 77 skipped (a tool or module is missing; ctest
SKIP_RETURN_CODE).
"""

import argparse
import json
import os
import re
import shlex
import subprocess
import sys

SKIP = 77
CONFIG_IN_CONTAINER = "/etc/goniobias/goniobias.json"
QOS_IN_CONTAINER = "/etc/goniobias/qos.xml"
K8S_CONFIG = "deploy/config/goniobias-k8s.json"
QOS_FILE = "deploy/qos/goniobias_qos.xml"
UID = 10001


class Problems:
    def __init__(self, check):
        self.check = check
        self.items = []

    def add(self, where, what):
        self.items.append(f"{where}: {what}")

    def finish(self):
        if self.items:
            for p in self.items:
                print(f"FAIL {self.check}: {p}")
            print(f"{self.check}: {len(self.items)} problem(s)")
            return 1
        print(f"{self.check}: ok")
        return 0


def need_yaml():
    try:
        import yaml  # noqa: F401
    except ImportError:
        print("SKIP: python3 module yaml (PyYAML) is missing; on Debian: apt-get install python3-yaml")
        sys.exit(SKIP)
    import yaml
    return yaml


def load_yaml_docs(path):
    yaml = need_yaml()
    with open(path, encoding="utf-8") as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


def read(root, rel):
    with open(os.path.join(root, rel), encoding="utf-8") as f:
        return f.read()


# ---- Dockerfile --------------------------------------------------------------------------------

def dockerfile_instructions(text):
    """(instruction, argument) pairs, continuation lines joined, comments dropped."""
    out, cur = [], ""
    for line in text.splitlines():
        s = line.strip()
        if not cur and (not s or s.startswith("#")):
            continue
        if cur and s.startswith("#"):
            continue
        if s.endswith("\\"):
            cur += s[:-1] + " "
            continue
        cur += s
        parts = cur.split(None, 1)
        out.append((parts[0].upper(), parts[1] if len(parts) > 1 else ""))
        cur = ""
    return out


def check_dockerfile(root):
    p = Problems("dockerfile")
    rel = "deploy/docker/Dockerfile"
    text = read(root, rel)
    ins = dockerfile_instructions(text)
    runs = [a for i, a in ins if i == "RUN"]
    froms = [a for i, a in ins if i == "FROM"]
    if len(froms) < 2:
        p.add(rel, "not multi-stage (expected a build and a runtime stage)")
    for f in froms:
        image = f.split()[0]
        if not (image.startswith("debian:12") or image.startswith("debian:bookworm") or image == "${DEBIAN_IMAGE}"):
            p.add(rel, f"FROM {image}: not Debian 12")
    args = {a.split("=", 1)[0]: a.split("=", 1)[1] for i, a in ins if i == "ARG" and "=" in a}
    base = args.get("DEBIAN_IMAGE", "")
    if "${DEBIAN_IMAGE}" in " ".join(froms) and not re.match(
            r"(debian|localhost/goniobias-base/debian|goniobias-base/debian):(12|bookworm)", base):
        p.add(rel, f"ARG DEBIAN_IMAGE={base}: not Debian 12 (debian:12*, or the debootstrap-made "
                   "localhost/goniobias-base/debian:12 of scripts/container-test.sh)")
    # The same meaning under Docker and OCI builders: buildah/podman's default OCI format drops
    # SHELL (RUN then runs under /bin/sh, dash) and HEALTHCHECK (built with --format docker).
    if any(i == "SHELL" for i, _ in ins):
        p.add(rel, "SHELL: the OCI image format has no such field (buildah drops it); write RUN in POSIX sh")
    for r in runs:
        body = re.sub(r"^(--mount=\S+\s+)+", "", r)
        if body.startswith("["):
            continue  # exec form: names its own interpreter
        for bashism in ("[[", "set -o pipefail", "<(", "$'", "source ", "function "):
            if bashism in body:
                p.add(rel, f"RUN uses {bashism!r}, which /bin/sh (dash) does not know: {body[:60]!r}")
    for i, a in ins:
        if i == "HEALTHCHECK" and "CMD" in a and not re.search(r"CMD\s+\[", a) and ("[[" in a or "/dev/tcp" in a):
            p.add(rel, "HEALTHCHECK in shell form runs under /bin/sh: use the exec form with /bin/bash")
    stops = [a for i, a in ins if i == "STOPSIGNAL"]
    if not stops or stops[-1].strip() not in ("SIGINT", "2"):
        p.add(rel, "no STOPSIGNAL SIGINT: fast-discovery-server ignores SIGTERM as PID 1 (stop = kill after the grace period)")
    if "# guard: runtime libraries" not in text:
        p.add(rel, "no '# guard: runtime libraries' marker: scripts/container-test.sh tests the RUN after it")
    elif not any("ldd " in r and "not found" in r and "exit 1" in r for r in runs):
        p.add(rel, "the runtime-library guard (ldd ... not found ... exit 1) is gone")
    # The README's install and build scripts, as the README and CI run them.
    if not any(re.search(r"(^|[\s/])scripts/install-deps\.sh(\s|$|&|;)", r) for r in runs):
        p.add(rel, "no RUN of scripts/install-deps.sh (the README's install script)")
    if not any("install-deps.sh --runtime" in r for r in runs):
        p.add(rel, "the runtime stage does not run install-deps.sh --runtime")
    builds = [r for r in runs if re.search(r"scripts/build\.sh", r)]
    if not builds:
        p.add(rel, "no RUN of scripts/build.sh (the README's build script)")
    readme = read(root, "README.md")
    for script in ("scripts/install-deps.sh",):
        if script not in readme:
            p.add("README.md", f"no longer mentions {script}; the image and the README must agree")
    cmake = read(root, "CMakeLists.txt")
    options = set(re.findall(r"option\(\s*([A-Z0-9_]+)", cmake))
    for b in builds:
        for opt in re.findall(r"-D([A-Z0-9_]+)=", b):
            if opt.startswith("CMAKE_"):
                continue
            if opt not in options:
                p.add(rel, f"-D{opt}: no such option() in CMakeLists.txt")
        for opt, want in (("GONIOBIAS_BUILD_TESTS", "OFF"), ("GONIOBIAS_BUILD_BENCH", "OFF")):
            if f"-D{opt}={want}" not in b:
                p.add(rel, f"scripts/build.sh without -D{opt}={want}")
        if "BUILD_TYPE=Release" not in b:
            p.add(rel, "scripts/build.sh without BUILD_TYPE=Release")
    users = [a for i, a in ins if i == "USER"]
    if not users:
        p.add(rel, "no USER: the container would run as root")
    else:
        last = users[-1].split(":")[0]
        if last in ("root", "0"):
            p.add(rel, f"USER {users[-1]}: root")
        elif last.isdigit() and int(last) != UID:
            p.add(rel, f"USER {users[-1]}: the k8s manifests assume uid {UID}")
    if not any(i == "HEALTHCHECK" and "/healthz" in a for i, a in ins):
        p.add(rel, "no HEALTHCHECK on /healthz")
    ep = [a for i, a in ins if i == "ENTRYPOINT"]
    cmd = [a for i, a in ins if i == "CMD"]
    try:
        if not ep or json.loads(ep[-1])[0] not in ("goniobias", "/usr/local/bin/goniobias"):
            p.add(rel, "ENTRYPOINT is not goniobias (exec form)")
        if not cmd or json.loads(cmd[-1]) != ["serve", "--config", CONFIG_IN_CONTAINER]:
            p.add(rel, f'CMD is not ["serve", "--config", "{CONFIG_IN_CONTAINER}"]')
    except (ValueError, IndexError) as e:
        p.add(rel, f"ENTRYPOINT/CMD not in JSON exec form: {e}")
    # Every file the build copies into the image must exist in the tree.
    for r in runs:
        for src in re.findall(r"install -D -m \d+ (\S+) ", r):
            if src.startswith("build/"):
                continue  # a build output, made by scripts/build.sh inside the image
            if not os.path.exists(os.path.join(root, src)):
                p.add(rel, f"installs {src}, which does not exist")
    dockerignore = os.path.join(root, ".dockerignore")
    if not os.path.exists(dockerignore):
        p.add(".dockerignore", "missing: local build trees would enter the build context")
    else:
        pats = [l.strip() for l in open(dockerignore, encoding="utf-8") if l.strip() and not l.startswith("#")]
        for must in (".git", "build*"):
            if must not in pats:
                p.add(".dockerignore", f"does not exclude {must}")
        for keep in ("scripts", "deploy", "core", "service", "idl", "CMakeLists.txt"):
            if keep in pats or keep + "/" in pats:
                p.add(".dockerignore", f"excludes {keep}, which the image build needs")
    return p.finish()


# ---- QoS profiles and configs --------------------------------------------------------------------

def participant_profiles(root):
    names = set()
    qos_dir = os.path.join(root, "deploy/qos")
    for f in sorted(os.listdir(qos_dir)):
        if f.endswith(".xml"):
            text = read(root, f"deploy/qos/{f}")
            names |= set(re.findall(r"<participant\s+profile_name=\"([^\"]+)\"", text))
    return names


def profile_flags(root):
    """(where, profile) for every --profile in the compose and k8s files."""
    out = []
    files = [("deploy/compose", f) for f in sorted(os.listdir(os.path.join(root, "deploy/compose")))]
    files += [("deploy/k8s", f) for f in sorted(os.listdir(os.path.join(root, "deploy/k8s")))]
    for d, f in files:
        if not f.endswith(".yaml"):
            continue
        rel = f"{d}/{f}"
        for doc in load_yaml_docs(os.path.join(root, rel)):
            for seq in iter_string_lists(doc):
                for i, a in enumerate(seq):
                    if a == "--profile" and i + 1 < len(seq):
                        out.append((rel, seq[i + 1]))
    return out


def iter_string_lists(node):
    if isinstance(node, dict):
        for v in node.values():
            yield from iter_string_lists(v)
    elif isinstance(node, list):
        if node and all(isinstance(x, str) for x in node):
            yield node
        for v in node:
            yield from iter_string_lists(v)


def check_configs(root):
    p = Problems("configs")
    profiles = participant_profiles(root)
    if not profiles:
        p.add("deploy/qos", "no <participant profile_name=...> found")
    cfg_dir = os.path.join(root, "deploy/config")
    files = sorted(f for f in os.listdir(cfg_dir) if f.endswith(".json"))
    if not files:
        p.add("deploy/config", "no *.json")
    for f in files:
        rel = f"deploy/config/{f}"
        try:
            doc = json.loads(read(root, rel))
        except ValueError as e:
            p.add(rel, f"not valid JSON: {e}")
            continue
        prof = doc.get("dds", {}).get("participant_profile") if isinstance(doc, dict) else None
        if prof is not None and prof not in profiles:
            p.add(rel, f"dds.participant_profile {prof!r} is not a profile of deploy/qos/*.xml {sorted(profiles)}")
    k8s = json.loads(read(root, K8S_CONFIG))
    if k8s.get("http", {}).get("address") not in ("0.0.0.0", "::"):
        p.add(K8S_CONFIG, "http.address must be 0.0.0.0: probes and Prometheus come from outside the pod")
    if not k8s.get("http", {}).get("port"):
        p.add(K8S_CONFIG, "http.port must be set: probes and the image HEALTHCHECK use /healthz")
    if k8s.get("dds", {}).get("qos_file") != QOS_IN_CONTAINER:
        p.add(K8S_CONFIG, f"dds.qos_file must be {QOS_IN_CONTAINER} (the mounted profile)")
    for where, prof in profile_flags(root):
        if prof not in profiles:
            p.add(where, f"--profile {prof!r} is not a profile of deploy/qos/*.xml")
    return p.finish()


# ---- compose -------------------------------------------------------------------------------------

def all_strings(node):
    if isinstance(node, str):
        yield node
    elif isinstance(node, dict):
        for k, v in node.items():
            yield from all_strings(k)
            yield from all_strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from all_strings(v)


def as_list(cmd):
    if cmd is None:
        return []
    return shlex.split(cmd) if isinstance(cmd, str) else [str(x) for x in cmd]


def env_map(env):
    if isinstance(env, dict):
        return {k: ("" if v is None else str(v)) for k, v in env.items()}
    out = {}
    for e in env or []:
        k, _, v = str(e).partition("=")
        out[k] = v
    return out


# Variables the compose files interpolate on purpose (each with a default, documented in the file).
COMPOSE_VARS = {"GONIOBIAS_HTTP_HOST_PORT", "GONIOBIAS_STANDBY_HOST_PORT", "GONIOBIAS_DEBIAN_IMAGE"}
COMPOSE_FILES = ("compose.yaml", "monitor.yaml", "standby.yaml")
WINDOW_SAMPLES = 256  # the service's default window (core EstimatorOptions)


def image_healthcheck(root):
    ins = dockerfile_instructions(read(root, "deploy/docker/Dockerfile"))
    return " ".join(a for i, a in ins if i == "HEALTHCHECK")


def check_compose_subset(p, where, name, svc):
    """What Debian 12's podman-compose 1.0.3 would silently ignore or mangle."""
    if "profiles" in svc:
        p.add(where, "profiles: podman-compose 1.0.3 ignores them (the service would start with every up); "
                     "use a compose file of its own")
    dep = svc.get("depends_on")
    if isinstance(dep, dict):
        p.add(where, "depends_on with conditions: podman-compose 1.0.3 ignores them; a list (start order)")
    if "init" in svc:
        p.add(where, "init: podman's --init needs catatonit, not installed with podman here; "
                     "the processes stop on signals as PID 1")
    hc = svc.get("healthcheck")
    if isinstance(hc, dict):
        if "disable" in hc:
            p.add(where, "healthcheck.disable: podman-compose 1.0.3 ignores it; write test: [\"NONE\"]")
        test = hc.get("test")
        if isinstance(test, list) and test != ["NONE"]:
            p.add(where, "healthcheck.test as a list: podman-compose 1.0.3 joins it into a broken "
                         "command; one shell string (or [\"NONE\"])")
        if isinstance(test, str) and ("[[" in test or "/dev/tcp" in test):
            p.add(where, "healthcheck.test runs under /bin/sh (dash): no [[ ]] or /dev/tcp")


def check_compose_service(p, root, where, name, svc, services, port, image_hc):
    compose_dir = os.path.join(root, "deploy/compose")
    if not svc.get("image") and not svc.get("build"):
        p.add(where, "neither image nor build")
    if svc.get("read_only") is not True:
        p.add(where, "read_only is not true")
    if not svc.get("tmpfs"):
        p.add(where, "no tmpfs (/tmp) with a read-only root")
    user = str(svc.get("user", "")).split(":")[0]
    if user in ("", "root", "0"):
        p.add(where, "user is not a fixed non-root uid")
    if "ALL" not in (svc.get("cap_drop") or []):
        p.add(where, "cap_drop does not include ALL")
    check_compose_subset(p, where, name, svc)
    hc = svc.get("healthcheck")
    cmd = as_list(svc.get("command"))
    if cmd[:1] == ["serve"]:
        test = " ".join(as_list((hc or {}).get("test"))) if isinstance(hc, dict) else ""
        if hc is None:
            if "/healthz" not in image_hc:
                p.add(where, "serve inherits the image's healthcheck, which is not on /healthz")
        elif "/healthz" not in test:
            p.add(where, "serve without a /healthz healthcheck")
    elif hc is None:
        p.add(where, "no healthcheck (the image's /healthz check only fits `serve`): define one or "
                     "test: [\"NONE\"]")
    elif not hc.get("test"):
        p.add(where, "healthcheck without test")
    if name != "discovery":
        env = env_map(svc.get("environment"))
        ds = env.get("ROS_DISCOVERY_SERVER", "")
        if ds != f"discovery:{port}":
            p.add(where, f"ROS_DISCOVERY_SERVER={ds!r}, expected 'discovery:{port}'")
        prof = cmd[cmd.index("--profile") + 1] if "--profile" in cmd else None
        if cmd[:1] in (["simulate"], ["monitor"]) and prof is None:
            p.add(where, f"{cmd[0]} without --profile: its default (goniobias_udp_loopback) cannot leave the container")
        if prof in ("goniobias_shm", "goniobias_default") and not svc.get("shm_size"):
            p.add(where, f"--profile {prof} uses shared memory: set shm_size (Docker's /dev/shm is 64 MiB)")
    if cmd[:1] == ["simulate"]:
        # The simulator sweeps --arc-deg (default 90) over the whole run: a window of 256 samples
        # must see enough of it, or every estimate is degenerate (short arc below 5 degrees).
        def opt(flag, default):
            return float(cmd[cmd.index(flag) + 1]) if flag in cmd else default
        rate, dur, arc = opt("--rate-hz", 0), opt("--duration-s", 0), opt("--arc-deg", 90.0)
        if rate > 0 and dur > 0:
            window_deg = arc * min(1.0, WINDOW_SAMPLES / (rate * dur))
            if window_deg < 20:
                p.add(where, f"a {WINDOW_SAMPLES}-sample window sees {window_deg:.1f} deg of the "
                             f"simulated arc (--arc-deg {arc:g} over {rate:g} Hz x {dur:g} s): "
                             "estimates would be degenerate; shorten the run or widen the arc")
    for v in svc.get("volumes") or []:
        src = v.get("source") if isinstance(v, dict) else str(v).split(":")[0]
        typ = v.get("type", "bind") if isinstance(v, dict) else "bind"
        if typ == "bind" and src and not os.path.exists(os.path.normpath(os.path.join(compose_dir, src))):
            p.add(where, f"bind source {src} does not exist")
    for dep in as_list(svc.get("depends_on")) if isinstance(svc.get("depends_on"), list) else (svc.get("depends_on") or {}):
        if dep not in services:
            p.add(where, f"depends_on unknown service {dep}")


def check_compose(root):
    p = Problems("compose")
    compose_dir = os.path.join(root, "deploy/compose")
    docs_by_file = {}
    for f in COMPOSE_FILES:
        rel = f"deploy/compose/{f}"
        if not os.path.exists(os.path.join(root, rel)):
            p.add(rel, "missing")
            continue
        docs = load_yaml_docs(os.path.join(root, rel))
        if len(docs) != 1:
            p.add(rel, f"{len(docs)} YAML documents, expected 1")
            continue
        docs_by_file[f] = docs[0]
    doc = docs_by_file.get("compose.yaml")
    if doc is None:
        return p.finish()
    services = doc.get("services") or {}
    for s in ("discovery", "goniobias", "simulate"):
        if s not in services:
            p.add("deploy/compose/compose.yaml", f"no service {s!r}")
    # A later -f file's service that compose.yaml defines too overrides only the keys it gives
    # (standby.yaml changes the primary's command): check that service as Compose merges it.
    def effective(f, name, svc):
        return {**services[name], **svc} if f != "compose.yaml" and name in services else svc

    merged = dict(services)
    for f in COMPOSE_FILES[1:]:
        for name, svc in ((docs_by_file.get(f) or {}).get("services") or {}).items():
            merged[name] = effective(f, name, svc)
    for f, d in docs_by_file.items():
        # Compose interpolates $VAR and ${VAR} everywhere; only the documented variables are meant.
        for s in all_strings(d):
            rest = s.replace("$$", "")
            for m in re.finditer(r"\$(\{([A-Za-z_][A-Za-z0-9_]*)(:?-[^}]*)?\}|[A-Za-z_][A-Za-z0-9_]*)?", rest):
                var = m.group(2)
                if var is None or var not in COMPOSE_VARS or not m.group(3):
                    p.add(f"deploy/compose/{f}", f"'$' that Compose would interpolate (write $$, or a "
                                                 f"documented variable with a default): {s[:60]!r}")
                    break
    disc = services.get("discovery", {})
    disc_cmd = as_list(disc.get("entrypoint")) + as_list(disc.get("command"))
    if not disc_cmd or os.path.basename(disc_cmd[0]) not in ("fast-discovery-server", "fastdds"):
        p.add("deploy/compose/compose.yaml", "discovery does not run fast-discovery-server / fastdds discovery")
    port = disc_cmd[disc_cmd.index("-p") + 1] if "-p" in disc_cmd else "11811"
    if disc_cmd and os.path.basename(disc_cmd[0]) == "fast-discovery-server" and disc.get("stop_signal") != "SIGINT":
        p.add("deploy/compose/compose.yaml", "discovery: fast-discovery-server stops on SIGINT only; set stop_signal: SIGINT")
    image_hc = image_healthcheck(root)
    for f, d in docs_by_file.items():
        for name, svc in (d.get("services") or {}).items():
            check_compose_service(p, root, f"deploy/compose/{f} services.{name}", name,
                                  effective(f, name, svc), merged, port, image_hc)
    for f in COMPOSE_FILES[1:]:
        for name, svc in ((docs_by_file.get(f) or {}).get("services") or {}).items():
            if name not in services and "dds" not in (svc.get("networks") or []):
                p.add(f"deploy/compose/{f} services.{name}", "not on the network dds of compose.yaml")
    build = (services.get("goniobias") or {}).get("build") or {}
    if isinstance(build, dict):
        ctx = os.path.normpath(os.path.join(compose_dir, build.get("context", ".")))
        if not os.path.exists(os.path.join(ctx, build.get("dockerfile", "Dockerfile"))):
            p.add("deploy/compose/compose.yaml", f"build: {build.get('dockerfile')} not found under context {build.get('context')}")
        if os.path.normpath(ctx) != os.path.normpath(root):
            p.add("deploy/compose/compose.yaml", "build context is not the repository root (the Dockerfile copies the whole tree)")
    return p.finish()


# ---- Kubernetes ------------------------------------------------------------------------------------

API = {
    "ConfigMap": "v1", "Service": "v1", "Secret": "v1", "ServiceAccount": "v1",
    "Deployment": "apps/v1", "StatefulSet": "apps/v1", "DaemonSet": "apps/v1",
    "PodDisruptionBudget": "policy/v1", "NetworkPolicy": "networking.k8s.io/v1",
    "Kustomization": "kustomize.config.k8s.io/v1beta1",
}
DNS1123 = re.compile(r"^[a-z0-9]([-a-z0-9]*[a-z0-9])?$")
VAR_REF = re.compile(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)")


def k8s_docs(root):
    out = []
    d = os.path.join(root, "deploy/k8s")
    for f in sorted(os.listdir(d)):
        if f.endswith(".yaml") or f.endswith(".yml"):
            rel = f"deploy/k8s/{f}"
            for i, doc in enumerate(load_yaml_docs(os.path.join(root, rel))):
                out.append((f"{rel}#{i}", doc))
    return out


def check_container(p, where, c, pod_sc, volumes):
    name = c.get("name", "?")
    w = f"{where} container {name}"
    if not c.get("image"):
        p.add(w, "no image")
    for probe in ("livenessProbe", "readinessProbe"):
        pr = c.get(probe)
        if not pr:
            p.add(w, f"no {probe}")
            continue
        kinds = [k for k in ("httpGet", "tcpSocket", "exec", "grpc") if k in pr]
        if len(kinds) != 1:
            p.add(w, f"{probe}: needs exactly one of httpGet/tcpSocket/exec/grpc")
        port = (pr.get("httpGet") or pr.get("tcpSocket") or {}).get("port")
        if isinstance(port, str) and port not in [x.get("name") for x in c.get("ports") or []]:
            p.add(w, f"{probe}: port {port!r} is not a named container port")
    res = c.get("resources") or {}
    for kind in ("requests", "limits"):
        for r in ("cpu", "memory"):
            if r not in (res.get(kind) or {}):
                p.add(w, f"resources.{kind}.{r} missing")
    sc = c.get("securityContext") or {}

    def eff(key):
        return sc.get(key, pod_sc.get(key))

    if eff("runAsNonRoot") is not True:
        p.add(w, "runAsNonRoot is not true")
    if eff("runAsUser") != UID:
        p.add(w, f"runAsUser is not {UID}")
    if sc.get("allowPrivilegeEscalation") is not False:
        p.add(w, "allowPrivilegeEscalation is not false")
    if sc.get("readOnlyRootFilesystem") is not True:
        p.add(w, "readOnlyRootFilesystem is not true")
    if "ALL" not in ((sc.get("capabilities") or {}).get("drop") or []):
        p.add(w, "capabilities.drop does not include ALL")
    if (eff("seccompProfile") or {}).get("type") != "RuntimeDefault":
        p.add(w, "seccompProfile is not RuntimeDefault")
    for m in c.get("volumeMounts") or []:
        if m.get("name") not in volumes:
            p.add(w, f"volumeMount {m.get('name')!r} has no volume")
    env_names = [e.get("name") for e in c.get("env") or []]
    for e in c.get("env") or []:
        fr = ((e.get("valueFrom") or {}).get("fieldRef") or {}).get("fieldPath")
        if fr and not re.match(r"^(metadata\.(name|namespace|uid|labels\['[^']+'\]|annotations\['[^']+'\])"
                               r"|spec\.(nodeName|serviceAccountName)|status\.(hostIP|hostIPs|podIP|podIPs))$", fr):
            p.add(w, f"env {e.get('name')}: fieldPath {fr!r} is not a downward-API env field")
    for a in (c.get("command") or []) + (c.get("args") or []):
        for ref in VAR_REF.findall(str(a)):
            if ref not in env_names:
                p.add(w, f"$({ref}) in command/args, but no env {ref} (it would stay literal)")
    for a in (c.get("command") or []) + (c.get("args") or []):
        if not isinstance(a, str):
            p.add(w, f"command/args entry {a!r} is not a string (quote numbers)")


def check_k8s(root):
    p = Problems("k8s")
    docs = k8s_docs(root)
    objs = []
    for where, doc in docs:
        if not isinstance(doc, dict):
            p.add(where, "not a mapping")
            continue
        kind, api = doc.get("kind"), doc.get("apiVersion")
        if not kind or not api:
            p.add(where, "apiVersion and kind are required")
            continue
        if kind in API and API[kind] != api:
            p.add(where, f"{kind} is {API[kind]}, not {api}")
        if kind == "Kustomization":
            for r in doc.get("resources") or []:
                if not os.path.exists(os.path.join(root, "deploy/k8s", r)):
                    p.add(where, f"resource {r} does not exist")
            continue
        name = (doc.get("metadata") or {}).get("name")
        if not name or not DNS1123.match(name) or len(name) > 63:
            p.add(where, f"metadata.name {name!r} is not a DNS-1123 label")
        objs.append((where, doc))
    listed = set()
    for where, doc in docs:
        if isinstance(doc, dict) and doc.get("kind") == "Kustomization":
            listed |= set(doc.get("resources") or [])
    if listed:
        for f in sorted(os.listdir(os.path.join(root, "deploy/k8s"))):
            if f.endswith(".yaml") and f != "kustomization.yaml" and f not in listed:
                p.add("deploy/k8s/kustomization.yaml", f"{f} is not listed in resources")
    by_kind = {}
    for where, doc in objs:
        by_kind.setdefault(doc["kind"], []).append((where, doc))
    configmaps = {d["metadata"]["name"]: d for _, d in by_kind.get("ConfigMap", [])}
    services = {d["metadata"]["name"]: d for _, d in by_kind.get("Service", [])}
    pod_labels = []  # (labels, container port names, where)
    workloads = by_kind.get("Deployment", []) + by_kind.get("StatefulSet", []) + by_kind.get("DaemonSet", [])
    if not by_kind.get("StatefulSet"):
        p.add("deploy/k8s", "no StatefulSet (the sharded service)")
    for where, doc in workloads:
        spec = doc.get("spec") or {}
        tmpl = spec.get("template") or {}
        labels = (tmpl.get("metadata") or {}).get("labels") or {}
        sel = (spec.get("selector") or {}).get("matchLabels") or {}
        if not sel:
            p.add(where, "spec.selector.matchLabels is required")
        for k, v in sel.items():
            if labels.get(k) != v:
                p.add(where, f"selector {k}={v} does not match the pod template labels")
        pod = tmpl.get("spec") or {}
        pod_sc = pod.get("securityContext") or {}
        volumes = {}
        for v in pod.get("volumes") or []:
            volumes[v.get("name")] = v
            cm = (v.get("configMap") or {}).get("name")
            if cm:
                if cm not in configmaps:
                    p.add(where, f"volume {v.get('name')}: ConfigMap {cm} is not defined in deploy/k8s")
                else:
                    data = configmaps[cm].get("data") or {}
                    for it in v["configMap"].get("items") or []:
                        if it.get("key") not in data:
                            p.add(where, f"volume {v.get('name')}: ConfigMap {cm} has no key {it.get('key')}")
        containers = pod.get("containers") or []
        if not containers:
            p.add(where, "no containers")
        ports = []
        for c in containers:
            check_container(p, where, c, pod_sc, volumes)
            ports += [x.get("name") for x in c.get("ports") or []]
        pod_labels.append((labels, ports, where))
        if doc["kind"] == "StatefulSet":
            svc = spec.get("serviceName")
            if svc not in services:
                p.add(where, f"serviceName {svc!r} is not a Service in deploy/k8s")
            elif (services[svc].get("spec") or {}).get("clusterIP") != "None":
                p.add(where, f"serviceName {svc!r} is not headless (clusterIP: None)")
            replicas = spec.get("replicas", 1)
            for c in containers:
                args = [str(a) for a in (c.get("command") or []) + (c.get("args") or [])]
                if "serve" in args:
                    if "--shard-count" not in args or "--shard-index" not in args:
                        p.add(where, "serve without --shard-index/--shard-count")
                    else:
                        n = args[args.index("--shard-count") + 1]
                        if n != str(replicas):
                            p.add(where, f"--shard-count {n} != replicas {replicas}: shards would be lost or doubled")
                    # pool.workers of the mounted config against the CPU limit: 0 means the
                    # node's core count, which a container's CPU limit does not change.
                    workers = json.loads(read(root, K8S_CONFIG)).get("pool", {}).get("workers", 0)
                    cpu = str(((c.get("resources") or {}).get("limits") or {}).get("cpu", "0"))
                    limit = float(cpu[:-1]) / 1000 if cpu.endswith("m") else float(cpu)
                    if workers == 0:
                        p.add(where, f"{K8S_CONFIG} pool.workers is 0 (= the node's cores): set it to the CPU limit")
                    elif workers > max(1.0, limit):
                        p.add(where, f"{K8S_CONFIG} pool.workers {workers} > CPU limit {cpu}: workers would be throttled")
    for where, doc in by_kind.get("Service", []):
        spec = doc.get("spec") or {}
        sel = spec.get("selector") or {}
        match = [x for x in pod_labels if all(x[0].get(k) == v for k, v in sel.items())]
        if not sel or not match:
            p.add(where, f"selector {sel} selects no pod template")
        for port in spec.get("ports") or []:
            tp = port.get("targetPort")
            if isinstance(tp, str) and not any(tp in m[1] for m in match):
                p.add(where, f"targetPort {tp!r} is not a container port name of the selected pods")
        ann = (doc.get("metadata") or {}).get("annotations") or {}
        if ann.get("prometheus.io/scrape") is not None:
            if ann.get("prometheus.io/scrape") != "true":
                p.add(where, "prometheus.io/scrape must be the string \"true\"")
            if str(ann.get("prometheus.io/port")) not in [str(x.get("port")) for x in spec.get("ports") or []] + \
                    [str(x.get("targetPort")) for x in spec.get("ports") or []]:
                p.add(where, "prometheus.io/port is not a port of this Service")
            if not isinstance(ann.get("prometheus.io/port"), str):
                p.add(where, "annotation values must be strings (quote the port)")
    if not any(((d.get("metadata") or {}).get("annotations") or {}).get("prometheus.io/scrape") == "true"
               for _, d in by_kind.get("Service", [])):
        p.add("deploy/k8s", "no Service with prometheus.io/scrape annotations for /metrics")
    check_k8s_standby(root, p)
    return p.finish()


# ---- the standby overlay (deploy/k8s-standby) ----------------------------------------------------

STANDBY_DIR = "deploy/k8s-standby"


def json_patch_add(doc, ops, p, where):
    """Applies the `add` operations of a JSON patch (RFC 6902) to a copy of doc, as kustomize does."""
    doc = json.loads(json.dumps(doc))
    for op in ops:
        if op.get("op") != "add":
            p.add(where, f"patch op {op.get('op')!r}: only add is checked here")
            continue
        parts = [x.replace("~1", "/").replace("~0", "~") for x in op["path"].split("/")[1:]]
        node = doc
        try:
            for key in parts[:-1]:
                node = node[int(key)] if isinstance(node, list) else node[key]
            last = parts[-1]
            if isinstance(node, list):
                node.insert(len(node) if last == "-" else int(last), op["value"])
            else:
                node[last] = op["value"]
        except (KeyError, IndexError, ValueError, TypeError):
            p.add(where, f"patch path {op['path']} does not exist in the base")
    return doc


def flag_value(args, flag):
    return args[args.index(flag) + 1] if flag in args and args.index(flag) + 1 < len(args) else None


def standby_statefulsets(root, p):
    """(primary as patched, standby, standby file's other objects), or None when absent."""
    kpath = os.path.join(root, STANDBY_DIR, "kustomization.yaml")
    if not os.path.exists(kpath):
        return None
    kz = load_yaml_docs(kpath)[0]
    where = f"{STANDBY_DIR}/kustomization.yaml"
    res = kz.get("resources") or []
    if not any(os.path.normpath(os.path.join(STANDBY_DIR, r)) == "deploy/k8s" for r in res):
        p.add(where, "resources must include the base (../k8s)")
    others = []
    standby = None
    for r in res:
        path = os.path.join(root, STANDBY_DIR, r)
        if not os.path.exists(path):
            p.add(where, f"resource {r} does not exist")
        elif os.path.isfile(path):
            for d in load_yaml_docs(path):
                if isinstance(d, dict) and d.get("kind") == "StatefulSet":
                    standby = (f"{STANDBY_DIR}/{r}", d)
                elif isinstance(d, dict):
                    others.append((f"{STANDBY_DIR}/{r}", d))
    if not any(i.get("name") == "goniobias" for i in kz.get("images") or []):
        p.add(where, "no images entry for goniobias (the base's does not reach the overlay's own resources)")
    base = [d for w, d in k8s_docs(root) if isinstance(d, dict) and d.get("kind") == "StatefulSet"]
    if not base or standby is None:
        p.add(where, "needs the base StatefulSet and a standby StatefulSet")
        return None
    primary = base[0]
    patched = False
    for pt in kz.get("patches") or []:
        t = pt.get("target") or {}
        if t.get("kind") == "StatefulSet" and t.get("name") == primary["metadata"]["name"]:
            ops = load_yaml_docs(os.path.join(root, STANDBY_DIR, pt["path"]))[0]
            primary = json_patch_add(primary, ops, p, f"{STANDBY_DIR}/{pt['path']}")
            patched = True
    if not patched:
        p.add(where, "no patch of the base StatefulSet: the primaries would stay SHARED")
    return (f"{where} (patched base)", primary), standby, others


def check_k8s_standby(root, p):
    got = standby_statefulsets(root, p)
    if got is None:
        return
    (pw, primary), (sw, standby), others = got
    pspec, sspec = primary["spec"], standby["spec"]
    pc = pspec["template"]["spec"]["containers"][0]
    sc = sspec["template"]["spec"]["containers"][0]
    check_container(p, sw, sc, sspec["template"]["spec"].get("securityContext") or {},
                    {v.get("name"): v for v in sspec["template"]["spec"].get("volumes") or []})
    pa, sa = [str(a) for a in pc.get("args") or []], [str(a) for a in sc.get("args") or []]
    for w, a in ((pw, pa), (sw, sa)):
        if "--exclusive-ownership" not in a:
            p.add(w, "serve without --exclusive-ownership: a standby pair needs EXCLUSIVE on both")
        if flag_value(a, "--warmup-ms") is None:
            p.add(w, "no --warmup-ms: a restarted replica would take channels back with an empty window")
    try:
        ps, ss = int(flag_value(pa, "--ownership-strength")), int(flag_value(sa, "--ownership-strength"))
        if not ps > ss:
            p.add(sw, f"standby strength {ss} is not below the primary's {ps}")
    except (TypeError, ValueError):
        p.add(sw, "--ownership-strength missing or not an integer on the primary or the standby")
    if pspec.get("replicas") != sspec.get("replicas") or flag_value(pa, "--shard-count") != flag_value(sa, "--shard-count"):
        p.add(sw, "replicas/--shard-count differ from the primary's: shards would have no standby or two")
    plab = pspec["template"]["metadata"]["labels"]
    slab = sspec["template"]["metadata"]["labels"]
    if plab.get("app.kubernetes.io/component") == slab.get("app.kubernetes.io/component"):
        p.add(sw, "same component label as the primaries: their Services and spread would mix the two")
    # Everything else of the pod is the primary's (one image, config, probes, limits, hardening).
    for key in ("image", "env", "ports", "startupProbe", "livenessProbe", "readinessProbe", "resources",
                "securityContext", "volumeMounts"):
        if pc.get(key) != sc.get(key):
            p.add(sw, f"container {key} differs from the primary's")
    for key in ("volumes", "securityContext", "terminationGracePeriodSeconds", "automountServiceAccountToken"):
        if pspec["template"]["spec"].get(key) != sspec["template"]["spec"].get(key):
            p.add(sw, f"pod {key} differs from the primary's")
    services = {d["metadata"]["name"]: d for _, d in others if d.get("kind") == "Service"}
    svc = services.get(sspec.get("serviceName"))
    if svc is None or (svc.get("spec") or {}).get("clusterIP") != "None":
        p.add(sw, f"serviceName {sspec.get('serviceName')!r} is not a headless Service of the overlay")
    elif any(slab.get(k) != v for k, v in (svc["spec"].get("selector") or {}).items()):
        p.add(sw, "its headless Service does not select the standby pods")
    for w, d in k8s_docs(root):
        if isinstance(d, dict) and d.get("kind") == "Service":
            sel = (d.get("spec") or {}).get("selector") or {}
            if sel and all(slab.get(k) == v for k, v in sel.items()):
                p.add(w, "a base Service selects the standby pods too")
    anti = ((sspec["template"]["spec"].get("affinity") or {}).get("podAntiAffinity") or {})
    terms = anti.get("preferredDuringSchedulingIgnoredDuringExecution") or []
    if not any("apps.kubernetes.io/pod-index" in ((t.get("podAffinityTerm") or {}).get("matchLabelKeys") or [])
               for t in terms):
        p.add(sw, "no podAntiAffinity against the primary of the same pod index")
    print(f"ok: standby overlay: primary strength {flag_value(pa, '--ownership-strength')}, standby "
          f"{flag_value(sa, '--ownership-strength')}, {sspec.get('replicas')} shards each")


# ---- ConfigMap in step with the repository's files ------------------------------------------------

CONFIGMAP_HEAD = """---
# GENERATED by `python3 tests/deploy/check_deploy.py configmap --write` from
# deploy/config/goniobias-k8s.json and deploy/qos/goniobias_qos.xml: edit those, then regenerate.
# ctest -L deploy (deploy_configmap_in_sync) fails when this file and its sources differ.
apiVersion: v1
kind: ConfigMap
metadata:
  name: goniobias-config
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/part-of: goniobias
data:
"""


def block(text):
    lines = text.rstrip("\n").split("\n")
    return "\n".join(("    " + l) if l else "" for l in lines) + "\n"


def render_configmap(root):
    cfg = read(root, K8S_CONFIG)
    qos = read(root, QOS_FILE)
    return CONFIGMAP_HEAD + "  goniobias.json: |\n" + block(cfg) + "  qos.xml: |\n" + block(qos)


def check_configmap(root, write):
    p = Problems("configmap")
    rel = "deploy/k8s/configmap.yaml"
    path = os.path.join(root, rel)
    want = render_configmap(root)
    if write:
        with open(path, "w", encoding="utf-8") as f:
            f.write(want)
        print(f"configmap: wrote {rel}")
    docs = load_yaml_docs(path)
    data = (docs[0].get("data") or {}) if docs else {}
    for key, src in (("goniobias.json", K8S_CONFIG), ("qos.xml", QOS_FILE)):
        if data.get(key, "").rstrip("\n") != read(root, src).rstrip("\n"):
            p.add(rel, f"data[{key}] differs from {src}; run: python3 tests/deploy/check_deploy.py configmap --write")
    return p.finish()


# ---- the service accepts what the files pass it --------------------------------------------------

def compose_serve_invocations(root, rel, mapping):
    out = []
    doc = load_yaml_docs(os.path.join(root, rel))[0]
    for name, svc in (doc.get("services") or {}).items():
        args = as_list(svc.get("command"))
        if svc.get("entrypoint") is None and args[:1] == ["serve"]:
            m = dict(mapping)
            for v in svc.get("volumes") or []:
                if isinstance(v, dict) and v.get("type", "bind") == "bind":
                    src = os.path.normpath(os.path.join("deploy/compose", v["source"]))
                    m[v["target"]] = src
            out.append((f"{rel} services.{name}", args, m))
    return out


def serve_invocations(root):
    """(where, args after the executable, {container path: repository path})."""
    out = []
    mapping = {CONFIG_IN_CONTAINER: K8S_CONFIG, QOS_IN_CONTAINER: QOS_FILE}
    ins = dockerfile_instructions(read(root, "deploy/docker/Dockerfile"))
    cmd = [a for i, a in ins if i == "CMD"]
    if cmd:
        out.append(("deploy/docker/Dockerfile CMD", json.loads(cmd[-1]), dict(mapping)))
    for f in COMPOSE_FILES:
        rel = f"deploy/compose/{f}"
        if os.path.exists(os.path.join(root, rel)):
            out += compose_serve_invocations(root, rel, mapping)
    workloads = list(k8s_docs(root))
    got = standby_statefulsets(root, Problems("standby"))
    if got is not None:
        workloads += [got[0], got[1]]
    for where, d in workloads:
        if not isinstance(d, dict) or d.get("kind") not in ("StatefulSet", "Deployment"):
            continue
        for c in d["spec"]["template"]["spec"].get("containers") or []:
            args = [str(a) for a in c.get("args") or []]
            if c.get("command") or args[:1] != ["serve"]:
                continue
            values = {}
            for e in c.get("env") or []:
                fr = ((e.get("valueFrom") or {}).get("fieldRef") or {}).get("fieldPath", "")
                if "value" in e:
                    values[e["name"]] = str(e["value"])
                elif "pod-index" in fr:
                    values[e["name"]] = "0"
                elif fr == "metadata.name":
                    values[e["name"]] = d["metadata"]["name"] + "-0"
                else:
                    values[e["name"]] = "x"
            args = [VAR_REF.sub(lambda mo: values.get(mo.group(1), mo.group(0)), a) for a in args]
            out.append((f"{where} container {c.get('name')}", args, dict(mapping)))
    return out


def check_service_args(root, exe):
    p = Problems("service-args")
    if not exe or not os.access(exe, os.X_OK):
        print(f"SKIP: no goniobias executable at {exe!r}")
        return SKIP
    for where, args, mapping in serve_invocations(root):
        run = [exe] + [os.path.join(root, mapping[a]) if a in mapping else a for a in args] + ["--print-config"]
        try:
            r = subprocess.run(run, capture_output=True, text=True, timeout=30)
        except subprocess.TimeoutExpired:
            p.add(where, "goniobias serve --print-config did not return within 30 s")
            continue
        shown = " ".join(shlex.quote(a) for a in ["goniobias"] + args)
        if r.returncode != 0:
            err = (r.stderr or r.stdout).strip().splitlines()
            p.add(where, f"`{shown}` refused (exit {r.returncode}): {' | '.join(err[:4])}")
            continue
        try:
            cfg = json.loads(r.stdout)
        except ValueError:
            p.add(where, f"`{shown} --print-config` printed no JSON")
            continue
        if cfg.get("http", {}).get("port", 0) == 0:
            p.add(where, "effective http.port is 0: no /healthz for the healthcheck and probes")
        print(f"ok: {where}: {shown}")
    return p.finish()


# ---- runtime packages cover what the binary links -----------------------------------------------

def dpkg_owner(path):
    cands = [path, os.path.realpath(path)]
    for c in list(cands):
        if c.startswith("/usr/"):
            cands.append(c[4:])
        else:
            cands.append("/usr" + c)
    for c in cands:
        r = subprocess.run(["dpkg-query", "-S", c], capture_output=True, text=True)
        if r.returncode == 0 and r.stdout.strip():
            line = r.stdout.strip().splitlines()[0]
            pkg = line.split(":", 1)[0] if ": " not in line.split(",")[0] else line.split(": ")[0]
            return pkg.split(":")[0].split(",")[0].strip()
    return None


def installed_depends(pkg):
    r = subprocess.run(["dpkg-query", "-W", "-f=${Status}\t${Pre-Depends}, ${Depends}\t${Provides}", pkg],
                       capture_output=True, text=True)
    if r.returncode != 0 or "install ok installed" not in r.stdout:
        return None
    _, deps, _ = r.stdout.split("\t", 2)
    return [d.strip() for d in deps.split(",") if d.strip()]


def runtime_closure(pkgs):
    seen, missing, todo = set(), [], list(pkgs)
    while todo:
        pk = todo.pop()
        if pk in seen:
            continue
        seen.add(pk)
        deps = installed_depends(pk)
        if deps is None:
            missing.append(pk)
            continue
        for d in deps:
            alts = [re.sub(r"\s*\(.*?\)", "", a).strip().split(":")[0] for a in d.split("|")]
            for a in alts:
                if installed_depends(a) is not None:
                    todo.append(a)
                    break
    return seen, missing


def check_runtime_deps(root, exe):
    p = Problems("runtime-deps")
    if not exe or not os.access(exe, os.X_OK):
        print(f"SKIP: no goniobias executable at {exe!r}")
        return SKIP
    m = re.search(r"runtime_pkgs=\(([^)]*)\)", read(root, "scripts/install-deps.sh"))
    if not m:
        p.add("scripts/install-deps.sh", "no runtime_pkgs=(...) list")
        return p.finish()
    runtime = m.group(1).split()
    closure, not_installed = runtime_closure(runtime)
    for pk in not_installed:
        if pk in runtime:
            print(f"SKIP: runtime package {pk} is not installed here; cannot compute the closure")
            return SKIP
    r = subprocess.run(["ldd", exe], capture_output=True, text=True)
    lacking = {}
    for line in r.stdout.splitlines():
        mm = re.match(r"\s*(\S+) => (\S+) \(", line)
        if not mm:
            if "not found" in line:
                p.add(exe, f"ldd: {line.strip()}")
            continue
        lib, path = mm.groups()
        owner = dpkg_owner(path)
        if owner is None:
            p.add(exe, f"{lib} ({path}) belongs to no Debian package")
        elif owner not in closure:
            lacking.setdefault(owner, []).append(lib)
    for owner, libs in sorted(lacking.items()):
        p.add("scripts/install-deps.sh", f"runtime_pkgs lacks {owner} (provides {', '.join(libs)}, linked by goniobias)")
    if lacking:
        print(f"runtime-deps: the runtime packages with their dependencies: {' '.join(sorted(closure))}")
    return p.finish()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", default=os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "../..")))
    ap.add_argument("check", choices=["dockerfile", "configs", "compose", "k8s", "configmap", "service-args",
                                      "runtime-deps", "all"])
    ap.add_argument("--exe", help="the goniobias executable (service-args, runtime-deps)")
    ap.add_argument("--write", action="store_true", help="configmap: regenerate deploy/k8s/configmap.yaml")
    a = ap.parse_args()
    root = a.root
    if a.check == "all":
        rcs = [check_dockerfile(root), check_configs(root), check_compose(root), check_k8s(root),
               check_configmap(root, False)]
        if a.exe:
            rcs += [check_service_args(root, a.exe), check_runtime_deps(root, a.exe)]
        return 1 if 1 in rcs else 0
    return {
        "dockerfile": lambda: check_dockerfile(root),
        "configs": lambda: check_configs(root),
        "compose": lambda: check_compose(root),
        "k8s": lambda: check_k8s(root),
        "configmap": lambda: check_configmap(root, a.write),
        "service-args": lambda: check_service_args(root, a.exe),
        "runtime-deps": lambda: check_runtime_deps(root, a.exe),
    }[a.check]()


if __name__ == "__main__":
    sys.exit(main())
