---
# JSON patch of the base StatefulSet goniobias (the primaries): EXCLUSIVE ownership, the higher
# strength, and a warm-up so that a restarted primary takes a channel back only with a full
# window (docs/deploy.md "Standby pair"). tests/deploy/check_deploy.py applies it the same way.
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --exclusive-ownership
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --ownership-strength
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: "20"
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: --warmup-ms
- op: add
  path: /spec/template/spec/containers/0/args/-
  value: "20000"
