---
# A standby per shard: kubectl apply -k deploy/k8s-standby   (instead of deploy/k8s, not in
# addition to it). It sits next to the base directory: kustomize refuses an overlay inside its base.
# The base (ConfigMap, discovery, the sharded StatefulSet goniobias and its Services) with the
# primaries switched to EXCLUSIVE ownership at strength 20, plus StatefulSet goniobias-standby:
# the same shards at strength 10. Consumers of this deployment must read with OWNERSHIP EXCLUSIVE
# (docs/service.md, consumer QoS; docs/deploy.md "Standby pair"); the base stays SHARED.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../k8s
  - goniobias-standby.yaml
patches:
  - path: primary-exclusive.yaml
    target:
      group: apps
      version: v1
      kind: StatefulSet
      name: goniobias
# The base's images entry does not reach this overlay's own StatefulSet: set it here as well.
images:
  - name: goniobias
    newName: goniobias
    newTag: dev
