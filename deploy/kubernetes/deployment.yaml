# Three sanrld replicas on one PostgreSQL 15 database (docs/cluster.md). The database itself
# is not here: give its URL and password in the Secret `sanrl` (secrets.example.yaml).
#
# The image: build it with docker/Dockerfile and load it into the cluster's nodes, e.g.
#   docker build -f docker/Dockerfile -t sanrl:latest .
#   kind load docker-image sanrl:latest                                   # kind
#   minikube image load sanrl:latest                                      # minikube
#   docker save sanrl:latest -o sanrl.tar && sudo k3s ctr images import sanrl.tar   # k3s
#   sudo ctr -n k8s.io images import sanrl.tar                           # any containerd node
# With podman, name it as Kubernetes does (docker.io/library/...), not localhost/sanrl:
#   podman build -f docker/Dockerfile -t docker.io/library/sanrl:latest .
#   podman save --format docker-archive -o sanrl.tar docker.io/library/sanrl:latest
#   kind load image-archive sanrl.tar                                     # or ctr import as above
# or push it to a registry and change `image:` below. imagePullPolicy: IfNotPresent uses a
# loaded image (with the tag `latest` Kubernetes would otherwise always pull).
#
#   kubectl apply -k deploy/kubernetes
#   kubectl rollout status deployment/sanrld
apiVersion: apps/v1
kind: Deployment
metadata:
  name: sanrld
  labels:
    app.kubernetes.io/name: sanrld
spec:
  replicas: 3
  selector:
    matchLabels:
      app.kubernetes.io/name: sanrld
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 1
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: sanrld
    spec:
      # SIGTERM: the replica hands its runs to the other replicas at once and exits; 30 s is
      # the bound after which the kubelet sends SIGKILL (then the runs resume elsewhere after
      # the lease, --lease, from their last committed episode).
      terminationGracePeriodSeconds: 30
      automountServiceAccountToken: false
      enableServiceLinks: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # The Secret files below are group-readable by 10001 (defaultMode 0440).
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Spread the replicas over nodes when there are several, so one node lost is one replica.
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: sanrld
      containers:
        - name: sanrld
          image: sanrl:latest
          imagePullPolicy: IfNotPresent
          # `args` replace the image's CMD and keep its ENTRYPOINT, which adds
          # --token-file /run/secrets/sanrl_token because the token is mounted there (so it
          # is not repeated here: a second --token-file would be refused).
          # $(VAR) is expanded by Kubernetes from `env` below: the pod's name is the replica's
          # name in run leases, its IP the address the other replicas relay streams from
          # (on an IPv6-only cluster write http://[$(POD_IP)]:8080).
          args:
            - --db
            - $(SANRL_DB_URL)
            - --db-password-file
            - /run/secrets/sanrl_db_password
            - --listen
            - 0.0.0.0:8080
            - --replica
            - $(POD_NAME)
            - --advertise
            - http://$(POD_IP):8080
            - --lease
            - "10"
          env:
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: POD_IP
              valueFrom:
                fieldRef:
                  fieldPath: status.podIP
            # postgresql://USER@HOST:PORT/DBNAME, without a password (sanrld refuses one, exit 2).
            - name: SANRL_DB_URL
              valueFrom:
                secretKeyRef:
                  name: sanrl
                  key: db-url
            # The image's entrypoint turns these into --log-level / --threads when non-empty.
            - name: SANRL_LOG_LEVEL
              value: info
            - name: SANRL_THREADS
              value: "2"
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          # Probes (all GET, no token needed):
          #   /v1/health/live   200 {"status":"ok"} whenever the process serves HTTP, also while
          #                     the database is down: a database outage must not restart every
          #                     pod. No answer (or not 200) three times: the kubelet restarts it.
          #   /v1/health/ready  200 when the replica reaches its database and is not stopping;
          #                     503 with a JSON error otherwise: the pod leaves the Service's
          #                     endpoints (no traffic) until it is 200 again; no restart.
          #   /v1/health        the summary (200; says whether the database is reachable), for
          #                     people and dashboards, not for probes.
          # Any status from 200 to 399 passes a Kubernetes httpGet probe; sanrld answers 200 or 503.
          startupProbe:
            # Up to 60 s to start (connect to PostgreSQL) before liveness counts.
            httpGet:
              path: /v1/health/live
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /v1/health/live
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          readinessProbe:
            httpGet:
              path: /v1/health/ready
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 2
            successThreshold: 1
          lifecycle:
            # A few seconds for the endpoints controller and kube-proxy to take the pod out of
            # the Service before SIGTERM, so new requests are not sent to a stopping replica.
            preStop:
              exec:
                command: ["sleep", "3"]
          resources:
            requests:
              cpu: 250m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: secrets
              mountPath: /run/secrets
              readOnly: true
            # The state is in PostgreSQL; the working directory and /tmp are scratch only.
            - name: scratch
              mountPath: /var/lib/sanrl
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: secrets
          secret:
            secretName: sanrl
            defaultMode: 0440
            items:
              - key: db-password
                path: sanrl_db_password
              - key: token
                path: sanrl_token
        - name: scratch
          emptyDir:
            sizeLimit: 64Mi
        - name: tmp
          emptyDir:
            sizeLimit: 64Mi
