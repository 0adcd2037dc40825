# One address for all replicas: any replica serves any request and any agent's stream.
# A ClusterIP Service balances TCP connections (kube-proxy), so a WebSocket
# (GET /v1/agents/{id}/stream, HTTP Upgrade) goes through it unchanged and stays on the pod
# it reached. Only pods whose readiness probe (/v1/health/ready) is 200 get connections.
#   kubectl port-forward service/sanrld 8080:8080      # then http://127.0.0.1:8080/
# An Ingress in front must pass Upgrade/Connection and allow long reads, e.g. for
# ingress-nginx the annotations nginx.ingress.kubernetes.io/proxy-read-timeout: "3600" and
# nginx.ingress.kubernetes.io/proxy-send-timeout: "3600" (it passes Upgrade by itself).
apiVersion: v1
kind: Service
metadata:
  name: sanrld
  labels:
    app.kubernetes.io/name: sanrld
spec:
  type: ClusterIP
  selector:
    app.kubernetes.io/name: sanrld
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
