---
# kubectl apply -k deploy/k8s      (kubectl kustomize deploy/k8s prints what would be applied)
# Set the image of your registry with:  kustomize edit set image goniobias=REGISTRY/goniobias:TAG
# configmap.yaml is generated from deploy/config/goniobias-k8s.json and deploy/qos/goniobias_qos.xml
# (python3 tests/deploy/check_deploy.py configmap --write); ctest -L deploy fails when it drifts.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - configmap.yaml
  - discovery.yaml
  - goniobias.yaml
images:
  - name: goniobias
    newName: goniobias
    newTag: dev
