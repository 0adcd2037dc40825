# A node drain takes at most one replica at a time: the other two keep serving, and the
# drained one hands its runs to them on SIGTERM.
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: sanrld
  labels:
    app.kubernetes.io/name: sanrld
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: sanrld
