# kubectl apply -k deploy/kubernetes
# The Secret `sanrl` is created beforehand (secrets.example.yaml shows how) and is not listed
# here, so applying never replaces it with placeholders.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: sanrl
resources:
  - deployment.yaml
  - service.yaml
  - poddisruptionbudget.yaml
# To use an image from a registry instead of a loaded sanrl:latest:
# images:
#   - name: sanrl
#     newName: registry.example.com/sanrl
#     newTag: "0.1.0"
