#!/bin/sh
# `kubectl kustomize deploy/k8s` renders (ctest deploy_kustomize): the kustomization, its resources
# and the ConfigMap parse as kustomize reads them, and the render holds every object the manifests
# define; so does the standby overlay deploy/k8s-standby (base + goniobias-standby, primaries
# patched to EXCLUSIVE). Offline: nothing is applied (no cluster here; docs/deploy.md).
# Usage: kustomize_render.sh REPO_ROOT [PYTHON]     Exit: 0 ok, 1 fails, 77 kubectl is missing.
set -eu
root=$1
py=${2:-python3}
if ! command -v kubectl >/dev/null 2>&1; then
  echo "SKIP: kubectl not found (not a Debian 12 package: install it from your Kubernetes distribution)"
  exit 77
fi
out=$(mktemp)
trap 'rm -f "$out"' EXIT
kubectl kustomize "$root/deploy/k8s" >"$out"
"$py" - "$out" "$root" <<'PY'
import os, sys, yaml
rendered = [d for d in yaml.safe_load_all(open(sys.argv[1])) if d]
got = sorted((d["kind"], d["metadata"]["name"]) for d in rendered)
want = []
k8s = os.path.join(sys.argv[2], "deploy/k8s")
for f in sorted(os.listdir(k8s)):
    if f.endswith(".yaml") and f != "kustomization.yaml":
        for d in yaml.safe_load_all(open(os.path.join(k8s, f))):
            if d and d.get("kind") != "Kustomization":
                want.append((d["kind"], d["metadata"]["name"]))
missing = sorted(set(want) - set(got))
for kind, name in got:
    print(f"rendered: {kind}/{name}")
if missing:
    print(f"FAIL: not in the render: {missing}")
    sys.exit(1)
print(f"kustomize: {len(got)} objects rendered")
PY
kubectl kustomize "$root/deploy/k8s-standby" >"$out"
"$py" - "$out" <<'PY'
import sys, yaml
docs = {(d["kind"], d["metadata"]["name"]): d for d in yaml.safe_load_all(open(sys.argv[1])) if d}
need = [("StatefulSet", "goniobias"), ("StatefulSet", "goniobias-standby"), ("Service", "goniobias-standby")]
missing = [k for k in need if k not in docs]
if missing:
    print(f"FAIL: standby overlay render lacks {missing}")
    sys.exit(1)
for name in ("goniobias", "goniobias-standby"):
    args = docs[("StatefulSet", name)]["spec"]["template"]["spec"]["containers"][0]["args"]
    if "--exclusive-ownership" not in args:
        print(f"FAIL: rendered {name} is not EXCLUSIVE")
        sys.exit(1)
print(f"kustomize standby overlay: {len(docs)} objects rendered, both StatefulSets EXCLUSIVE")
PY
