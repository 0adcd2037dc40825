# The Secret the Deployment reads (keys db-url, db-password, token). An example with
# placeholders: it is NOT in kustomization.yaml, so `kubectl apply -k` never overwrites a real
# one with it.
#
# Better than editing this file (nothing written to disk, nothing to commit by mistake):
#   kubectl create secret generic sanrl \
#     --from-literal=db-url='postgresql://sanrl@postgres.example.internal:5432/sanrl' \
#     --from-file=db-password=./sanrl_db_password \
#     --from-file=token=./sanrl_token
# with the files made by
#   printf '%s' "$(openssl rand -hex 32)" > sanrl_db_password && chmod 0600 sanrl_db_password
#   printf '%s' "$(openssl rand -hex 32)" > sanrl_token       && chmod 0600 sanrl_token
# (and the same password given to the PostgreSQL role: ALTER ROLE sanrl PASSWORD '...').
# To change one later:
#   kubectl create secret generic sanrl ... --dry-run=client -o yaml | kubectl apply -f -
#   kubectl rollout restart deployment/sanrld
#
# Or fill in the placeholders below and `kubectl apply -f deploy/kubernetes/secrets.example.yaml`.
# db-url never holds the password: sanrld refuses a --db with one (exit 2), since ps shows it.
apiVersion: v1
kind: Secret
metadata:
  name: sanrl
  labels:
    app.kubernetes.io/name: sanrld
type: Opaque
stringData:
  # postgresql://USER@HOST:PORT/DBNAME
  db-url: postgresql://sanrl@postgres:5432/sanrl
  # The PostgreSQL password of USER.
  db-password: CHANGE-ME-database-password
  # The bearer token state-changing requests need (GETs need none).
  token: CHANGE-ME-bearer-token
