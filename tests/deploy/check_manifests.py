#!/usr/bin/env python3
"""Static check of the cluster's deployment files against the real sanrld and the API contract.

    python3 tests/deploy/check_manifests.py path/to/sanrld path/to/source-dir

CTest runs it as `deploy.manifests` (tests/CMakeLists.txt). Nothing is started but
`sanrld --help` and, when nginx is installed, `nginx -t` on a copy of the nginx config; no
container runs. What is checked, as far as one machine allows:

- every YAML file of docker/ and deploy/kubernetes/ parses (PyYAML, python3-yaml);
- every sanrld flag used in the compose files' commands, the Kubernetes container args and
  the Dockerfile's CMD and ENTRYPOINT is in the real `sanrld --help` (flag names parsed from it);
- each replica gives the cluster flags (--db postgresql://... without a password,
  --db-password-file, --listen, --replica, --advertise), with distinct replica names, and
  --advertise names the replica itself (its compose service; the pod's IP in Kubernetes);
- the ports agree: --listen, --advertise, exposed/container port, health check and probe
  ports, the Service's targetPort, nginx's upstream ports (and its listen port the published one);
- the health check and probe paths are paths of api/openapi.yaml (read now, not remembered),
  liveness on /v1/health/live and readiness on /v1/health/ready;
- the password and token files given to sanrld are where the secrets are mounted, and every
  Secret key the Deployment uses is in secrets.example.yaml;
- kustomization.yaml's resources exist; nginx's upstream is the compose replicas and its
  stream location passes the WebSocket upgrade with long timeouts;
- `nginx -t` accepts docker/nginx.cluster.conf (upstream hosts replaced by 127.0.0.1, a
  temporary prefix, pid and logs), skipped with a note when nginx is not installed.

Prints one line per check (ok / FAIL / skip) and ends with `check_manifests: N passed,
M failed`; exit status 1 on any failure, 2 on bad usage.
"""
from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from urllib.parse import urlsplit

try:
    import yaml
except ImportError:  # pragma: no cover - reported as a failure, not a traceback
    print("check_manifests: FAIL PyYAML is not installed (Debian: python3-yaml, see docker/install-deps.sh)")
    sys.exit(1)

COMPOSE_CLUSTER = "docker/compose.cluster.yaml"
COMPOSE_SINGLE = "docker/compose.yaml"
DOCKERFILE = "docker/Dockerfile"
NGINX_CONF = "docker/nginx.cluster.conf"
K8S_DIR = "deploy/kubernetes"
OPENAPI = "api/openapi.yaml"
SECRETS_DIR = "/run/secrets"
LIVE = "/v1/health/live"
READY = "/v1/health/ready"

passed = 0
failed = 0


def ok(what: str) -> None:
    global passed
    passed += 1
    print(f"ok   {what}")


def fail(what: str) -> None:
    global failed
    failed += 1
    print(f"FAIL {what}")


def check(cond: bool, what: str, why: str = "") -> bool:
    if cond:
        ok(what)
    else:
        fail(f"{what}{': ' + why if why else ''}")
    return cond


# --------------------------------------------------------------------------- inputs


def load_yaml_files(src: str) -> dict[str, list]:
    """Every YAML file of docker/ and deploy/kubernetes/, parsed (a list of documents each)."""
    files = []
    for folder in ("docker", K8S_DIR):
        full = os.path.join(src, folder)
        if not os.path.isdir(full):
            fail(f"{folder}/ exists")
            continue
        for name in sorted(os.listdir(full)):
            if name.endswith((".yaml", ".yml")):
                files.append(f"{folder}/{name}")
    docs: dict[str, list] = {}
    for rel in files:
        try:
            with open(os.path.join(src, rel), encoding="utf-8") as f:
                parsed = [d for d in yaml.safe_load_all(f) if d is not None]
        except (OSError, yaml.YAMLError) as e:
            fail(f"{rel} parses as YAML: {e}")
            continue
        if check(bool(parsed) and all(isinstance(d, dict) for d in parsed), f"{rel} parses as YAML",
                 "empty, or a document that is not a mapping"):
            docs[rel] = parsed
    for rel in (COMPOSE_CLUSTER, COMPOSE_SINGLE, f"{K8S_DIR}/deployment.yaml", f"{K8S_DIR}/service.yaml",
                f"{K8S_DIR}/secrets.example.yaml", f"{K8S_DIR}/kustomization.yaml"):
        if not os.path.exists(os.path.join(src, rel)):
            fail(f"{rel} exists")
    return docs


def help_flags(sanrld: str) -> set[str] | None:
    """The long flag names of the real `sanrld --help` (boost's table: `  --name arg ...`)."""
    try:
        r = subprocess.run([sanrld, "--help"], capture_output=True, text=True, timeout=20)
    except (OSError, subprocess.TimeoutExpired) as e:
        fail(f"`{sanrld} --help` runs: {e}")
        return None
    if not check(r.returncode == 0, "`sanrld --help` exits 0", f"exit {r.returncode}: {r.stderr.strip()}"):
        return None
    flags = set()
    for line in r.stdout.splitlines():
        # An option's row starts two spaces in; wrapped descriptions start much further.
        m = re.match(r"^ {1,4}(?:-\w \[ )?--([A-Za-z0-9][A-Za-z0-9-]*)", line)
        if m:
            flags.add(m.group(1))
    check({"listen", "db", "help"} <= flags, "the flag names are read from `sanrld --help`",
          f"found only {sorted(flags)} in:\n{r.stdout}")
    return flags


def openapi_paths(src: str) -> set[str] | None:
    try:
        with open(os.path.join(src, OPENAPI), encoding="utf-8") as f:
            spec = yaml.safe_load(f)
        paths = set((spec or {}).get("paths") or {})
    except (OSError, yaml.YAMLError, AttributeError) as e:
        fail(f"{OPENAPI} is read: {e}")
        return None
    check(bool(paths), f"{OPENAPI} has paths")
    return paths


def flag_value(args: list[str], flag: str) -> str | None:
    """The value of `--flag V` or `--flag=V` (the last one, as boost would refuse repeats anyway)."""
    value = None
    for i, a in enumerate(args):
        if a == f"--{flag}" and i + 1 < len(args):
            value = args[i + 1]
        elif a.startswith(f"--{flag}="):
            value = a.split("=", 1)[1]
    return value


def flags_of(args: list[str]) -> list[str]:
    return [a[2:].split("=", 1)[0] for a in args if a.startswith("--") and len(a) > 2]


def port_of_address(text: str | None) -> int | None:
    """The port of ADDR:PORT or of a URL; None when there is none."""
    if not text:
        return None
    if "://" in text:
        try:
            return urlsplit(text.replace("$(POD_IP)", "pod-ip")).port
        except ValueError:
            return None
    m = re.search(r":(\d+)$", text)
    return int(m.group(1)) if m else None


def healthcheck_target(test) -> tuple[int | None, str | None]:
    """The /dev/tcp port and the GET path of a bash health check (compose or Dockerfile)."""
    text = " ".join(test) if isinstance(test, list) else str(test or "")
    port = re.search(r"/dev/tcp/[^/\s]+/(\d+)", text)
    path = re.search(r"GET (/\S*) HTTP/", text)
    return (int(port.group(1)) if port else None, path.group(1) if path else None)


# --------------------------------------------------------------------------- sanrld's flags


class Ports:
    """Every port that must be the one sanrld listens on, with where it was found."""

    def __init__(self, scope: str):
        self.scope = scope
        self.seen: list[tuple[str, int | None]] = []

    def add(self, where: str, port: int | None) -> None:
        self.seen.append((where, port))

    def check(self) -> None:
        missing = [w for w, p in self.seen if p is None]
        values = {p for _, p in self.seen if p is not None}
        listing = ", ".join(f"{w}={p}" for w, p in self.seen)
        if missing:
            fail(f"{self.scope}: no port found in {', '.join(missing)}")
        check(len(values) == 1, f"{self.scope}: the ports agree ({len(self.seen)} places)", f"they differ: {listing}")


def check_flags(where: str, args: list[str], known: set[str] | None) -> None:
    if known is None:
        return
    unknown = [f for f in flags_of(args) if f not in known]
    check(not unknown, f"{where}: every flag is one of `sanrld --help`",
          "; ".join(f"--{f} is not in `sanrld --help`" for f in unknown))


def check_replica_args(where: str, args: list[str]) -> None:
    db = flag_value(args, "db") or ""
    if check(db.startswith("postgresql://") or db.startswith("$("), f"{where}: --db is a PostgreSQL URI",
             f"--db is {db!r}"):
        if db.startswith("postgresql://"):
            userinfo = urlsplit(db).netloc.rpartition("@")[0]
            check(":" not in userinfo, f"{where}: --db holds no password", "sanrld refuses one (exit 2)")
    for flag in ("db-password-file", "listen", "replica", "advertise"):
        check(flag_value(args, flag) is not None, f"{where}: --{flag} is given")


def is_sanrld_service(svc: dict) -> bool:
    built = (svc.get("build") or {}) if isinstance(svc.get("build"), dict) else {}
    image = str(svc.get("image") or "")
    return (image.startswith("sanrl:") or built.get("dockerfile") == "docker/Dockerfile") and "entrypoint" not in svc


def command_list(cmd) -> list[str]:
    if cmd is None:
        return []
    return [str(a) for a in cmd] if isinstance(cmd, list) else shlex.split(str(cmd))


def service_secret_names(svc: dict) -> set[str]:
    names = set()
    for s in svc.get("secrets") or []:
        names.add(s if isinstance(s, str) else s.get("source"))
    return names


def check_compose_cluster(compose: dict, known: set[str] | None, paths: set[str] | None, nginx: dict) -> None:
    rel = COMPOSE_CLUSTER
    services = compose.get("services") or {}
    defined_secrets = set((compose.get("secrets") or {}).keys())
    replicas = {n: s for n, s in services.items() if is_sanrld_service(s)}
    check(len(replicas) >= 2, f"{rel}: several sanrld replicas", f"found {sorted(replicas)}")
    ports = Ports(rel)
    names = []
    for name, svc in sorted(replicas.items()):
        where = f"{rel} {name}"
        args = command_list(svc.get("command"))
        check_flags(f"{where} command", args, known)
        check_replica_args(where, args)
        names.append(flag_value(args, "replica"))
        advertise = flag_value(args, "advertise")
        if advertise:
            check(urlsplit(advertise).hostname == name, f"{where}: --advertise names the service itself",
                  f"{advertise} is not http://{name}:PORT")
        ports.add(f"{name} --listen", port_of_address(flag_value(args, "listen")))
        ports.add(f"{name} --advertise", port_of_address(advertise))
        for e in svc.get("expose") or []:
            ports.add(f"{name} expose", int(str(e).split("/")[0]))
        for p in svc.get("ports") or []:
            ports.add(f"{name} ports (container side)", int(str(p).split(":")[-1].split("/")[0]))
        hc = (svc.get("healthcheck") or {}).get("test")
        if check(hc is not None, f"{where}: has a health check"):
            hc_port, hc_path = healthcheck_target(hc)
            ports.add(f"{name} healthcheck", hc_port)
            check_path(f"{where} healthcheck", hc_path, paths)
        # The secrets the flags name are the ones mounted.
        mounted = service_secret_names(svc)
        for s in mounted:
            check(s in defined_secrets, f"{where}: secret {s} is defined at the top level", f"{rel} has no secrets.{s}")
        pw = flag_value(args, "db-password-file")
        if pw:
            check(os.path.dirname(pw) == SECRETS_DIR and os.path.basename(pw) in mounted,
                  f"{where}: --db-password-file is a mounted secret", f"{pw} is not /run/secrets/<one of {sorted(mounted)}>")
        check("sanrl_token" in mounted, f"{where}: the token secret is mounted (the entrypoint adds --token-file)")
        db_host = urlsplit(flag_value(args, "db") or "").hostname
        if db_host:
            check(db_host in services, f"{where}: --db's host is a compose service", f"no service {db_host}")
            dep = (svc.get("depends_on") or {})
            cond = dep.get(db_host, {}).get("condition") if isinstance(dep, dict) else None
            check(cond == "service_healthy", f"{where}: depends on {db_host} being healthy", f"condition is {cond}")
    check(len(names) == len(set(names)), f"{rel}: the --replica names are distinct", f"{names}")

    pg = services.get("postgres") or {}
    check(str(pg.get("image", "")).startswith("postgres:15"), f"{rel}: postgres is the official postgres:15 image",
          f"image is {pg.get('image')}")
    check("pg_isready" in json.dumps((pg.get("healthcheck") or {}).get("test")), f"{rel}: postgres health check is pg_isready")
    pw_env = (pg.get("environment") or {}).get("POSTGRES_PASSWORD_FILE", "")
    check(pw_env.startswith(SECRETS_DIR + "/") and os.path.basename(pw_env) in service_secret_names(pg),
          f"{rel}: postgres takes its password from a mounted secret", f"POSTGRES_PASSWORD_FILE={pw_env!r}")
    data = [v for v in pg.get("volumes") or [] if str(v).split(":")[-1].startswith("/var/lib/postgresql/data")]
    check(bool(data) and str(data[0]).split(":")[0] in (compose.get("volumes") or {}),
          f"{rel}: postgres data on a named volume", f"volumes {pg.get('volumes')}")

    # nginx: its upstream is the replicas, on their port; it publishes its listen port on loopback.
    ngx = services.get("nginx") or {}
    check(str(ngx.get("image", "")).startswith("nginx"), f"{rel}: nginx is the official nginx image")
    mounts = [str(v) for v in ngx.get("volumes") or []]
    check(any(v.split(":")[0] == "./" + os.path.basename(NGINX_CONF) for v in mounts),
          f"{rel}: nginx mounts {NGINX_CONF}", f"volumes {mounts}")
    upstream_hosts = [h for h, _ in nginx["servers"]]
    check(sorted(upstream_hosts) == sorted(replicas), f"{NGINX_CONF}: the upstream is the compose replicas",
          f"upstream {sorted(upstream_hosts)}, replicas {sorted(replicas)}")
    for host, port in nginx["servers"]:
        ports.add(f"nginx upstream {host}", port)
    ports.check()
    published = [str(p) for p in ngx.get("ports") or []]
    for p in published:
        parts = p.split(":")
        check(len(parts) == 3 and parts[0] == "127.0.0.1", f"{rel}: nginx publishes {p} on loopback only",
              "expected 127.0.0.1:HOST:CONTAINER")
        check(int(parts[-1]) in nginx["listen"], f"{rel}: nginx's published port {parts[-1]} is its listen port",
              f"nginx listens on {nginx['listen']}")
    check(bool(published), f"{rel}: nginx publishes a port")


def check_path(where: str, path: str | None, paths: set[str] | None) -> None:
    if path is None:
        fail(f"{where}: no HTTP path found")
        return
    if paths is None:
        return
    check(path in paths, f"{where}: {path} is a path of {OPENAPI}",
          f"{OPENAPI} has no path {path} (yet?): add it to the contract")


# --------------------------------------------------------------------------- nginx


def parse_nginx(src: str) -> dict:
    with open(os.path.join(src, NGINX_CONF), encoding="utf-8") as f:
        text = f.read()
    body = "\n".join(line.split("#", 1)[0] for line in text.splitlines())
    up = re.search(r"upstream\s+\S+\s*\{([^}]*)\}", body)
    servers = []
    if up:
        for host, port in re.findall(r"\bserver\s+([A-Za-z0-9_.-]+):(\d+)", up.group(1)):
            servers.append((host, int(port)))
    listen = [int(p) for p in re.findall(r"\blisten\s+(?:[\d.]+:)?(\d+)", body)]
    stream = None
    for m in re.finditer(r"location\s+~\*?\s+(\S+)\s*\{([^}]*)\}", body):
        try:
            if re.search(m.group(1), "/v1/agents/0123abcd/stream"):
                stream = m.group(2)
        except re.error:
            pass
    return {"text": text, "body": body, "servers": servers, "listen": listen, "stream": stream}


def nginx_seconds(value: str) -> float:
    m = re.fullmatch(r"(\d+)(ms|s|m|h|d)?", value)
    if not m:
        return 0
    return int(m.group(1)) * {"ms": 0.001, None: 1, "s": 1, "m": 60, "h": 3600, "d": 86400}[m.group(2)]


def check_nginx(nginx: dict) -> None:
    body = nginx["body"]
    check(bool(nginx["servers"]), f"{NGINX_CONF}: an upstream with servers")
    check(bool(nginx["listen"]), f"{NGINX_CONF}: a listen port")
    stream = nginx["stream"]
    if not check(stream is not None, f"{NGINX_CONF}: a location for /v1/agents/{{id}}/stream"):
        return
    check(re.search(r"proxy_set_header\s+Upgrade\s+\$http_upgrade", stream) is not None,
          f"{NGINX_CONF}: the stream passes Upgrade")
    check(re.search(r"proxy_set_header\s+Connection\s+\$\w+", stream) is not None,
          f"{NGINX_CONF}: the stream passes Connection: upgrade")
    check(re.search(r"proxy_http_version\s+1\.1", body) is not None, f"{NGINX_CONF}: HTTP/1.1 to the upstream")
    read = re.search(r"proxy_read_timeout\s+(\S+);", stream)
    check(read is not None and nginx_seconds(read.group(1)) >= 600, f"{NGINX_CONF}: the stream's read timeout is long",
          f"proxy_read_timeout {read.group(1) if read else 'unset (60s)'}")
    nxt = re.search(r"proxy_next_upstream\s+([^;]*);", body)
    words = nxt.group(1).split() if nxt else []
    check({"error", "http_503"} <= set(words) and "non_idempotent" not in words,
          f"{NGINX_CONF}: passive failover on errors and 503, idempotent requests only", f"proxy_next_upstream {words}")


def run_nginx_t(src: str, nginx: dict) -> None:
    exe = shutil.which("nginx") or next((p for p in ("/usr/sbin/nginx", "/usr/local/sbin/nginx") if os.access(p, os.X_OK)), None)
    if exe is None:
        print(f"skip `nginx -t` on {NGINX_CONF}: nginx is not installed (not a project dependency)")
        return
    with tempfile.TemporaryDirectory(prefix="sanrl-nginx-") as tmp:
        text = nginx["text"]
        # Upstream names only resolve on the compose network.
        for host, _ in nginx["servers"]:
            text = re.sub(rf"\bserver\s+{re.escape(host)}:", "server 127.0.0.1:", text)
        # Unprivileged: no user switch, and pid, logs and temp files under the temporary prefix.
        text = re.sub(r"^\s*(user|pid|error_log)\s[^;]*;", "", text, flags=re.M)
        text = re.sub(r"\baccess_log\s+[^;\s]+", f"access_log {tmp}/access.log", text)
        temps = "".join(f"    {d}_temp_path {tmp}/{d};\n" for d in ("client_body", "proxy", "fastcgi", "uwsgi", "scgi"))
        text = re.sub(r"^http\s*\{\n", "http {\n" + temps, text, count=1, flags=re.M)
        conf = os.path.join(tmp, "nginx.conf")
        with open(conf, "w", encoding="utf-8") as f:
            f.write(text)
        cmd = [exe, "-t", "-q", "-p", tmp + "/", "-c", conf, "-g", f"pid {tmp}/nginx.pid; error_log {tmp}/error.log;"]
        help_text = subprocess.run([exe, "-h"], capture_output=True, text=True).stderr
        if re.search(r"^\s*-e ", help_text, flags=re.M):
            cmd[2:2] = ["-e", f"{tmp}/error.log"]
        try:
            r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired) as e:
            fail(f"`nginx -t` runs: {e}")
            return
        check(r.returncode == 0, f"`nginx -t` accepts {NGINX_CONF}", (r.stderr + r.stdout).strip())


# --------------------------------------------------------------------------- Kubernetes


def k8s_objects(docs: dict[str, list]) -> dict[str, list[tuple[str, dict]]]:
    by_kind: dict[str, list[tuple[str, dict]]] = {}
    for rel, parsed in docs.items():
        if rel.startswith(K8S_DIR + "/"):
            for d in parsed:
                by_kind.setdefault(str(d.get("kind")), []).append((rel, d))
    return by_kind


def check_kubernetes(src: str, docs: dict[str, list], known: set[str] | None, paths: set[str] | None) -> None:
    objs = k8s_objects(docs)
    deps = objs.get("Deployment", [])
    if not check(len(deps) == 1, f"{K8S_DIR}: one Deployment", f"found {len(deps)}"):
        return
    rel, dep = deps[0]
    spec = dep.get("spec") or {}
    pod = ((spec.get("template") or {}).get("spec")) or {}
    check(spec.get("replicas") == 3, f"{rel}: 3 replicas", f"replicas {spec.get('replicas')}")
    grace = pod.get("terminationGracePeriodSeconds")
    check(isinstance(grace, int) and 20 <= grace <= 120, f"{rel}: terminationGracePeriodSeconds about 30", f"{grace}")
    psc = pod.get("securityContext") or {}
    check(psc.get("runAsNonRoot") is True and psc.get("runAsUser") == 10001,
          f"{rel}: runs as non-root uid 10001 (the image's sanrl)", f"securityContext {psc}")
    containers = pod.get("containers") or []
    if not check(len(containers) == 1, f"{rel}: one container"):
        return
    c = containers[0]
    where = f"{rel} container {c.get('name')}"
    args = [str(a) for a in (c.get("command") or []) + (c.get("args") or [])]
    check("command" not in c, f"{where}: keeps the image's entrypoint (args only)")
    check_flags(f"{where} args", args, known)
    check_replica_args(where, args)
    env = {e.get("name"): e for e in c.get("env") or []}
    # $(VAR) in args: each must be a variable of env.
    for var in sorted(set(re.findall(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)", " ".join(args)))):
        check(var in env, f"{where}: $({var}) in args is defined in env")
    field = lambda name: (((env.get(name) or {}).get("valueFrom") or {}).get("fieldRef") or {}).get("fieldPath")
    check(flag_value(args, "replica") == "$(POD_NAME)" and field("POD_NAME") == "metadata.name",
          f"{where}: --replica is the pod's name (downward API)")
    adv = flag_value(args, "advertise") or ""
    check("$(POD_IP)" in adv and field("POD_IP") == "status.podIP", f"{where}: --advertise is the pod's IP (downward API)",
          f"--advertise {adv!r}")
    check(flag_value(args, "db") == "$(SANRL_DB_URL)" and "secretKeyRef" in ((env.get("SANRL_DB_URL") or {}).get("valueFrom") or {}),
          f"{where}: --db comes from a Secret key")
    csc = c.get("securityContext") or {}
    check(csc.get("readOnlyRootFilesystem") is True and csc.get("allowPrivilegeEscalation") is False,
          f"{where}: read-only root filesystem, no privilege escalation")
    check(bool((c.get("resources") or {}).get("requests")), f"{where}: resource requests")

    # Ports: named container ports, probes, Service, --listen, --advertise.
    named = {p.get("name"): p.get("containerPort") for p in c.get("ports") or [] if p.get("name")}
    resolve = lambda port: named.get(port) if isinstance(port, str) else port
    ports = Ports(K8S_DIR)
    ports.add("--listen", port_of_address(flag_value(args, "listen")))
    ports.add("--advertise", port_of_address(adv))
    for p in c.get("ports") or []:
        ports.add(f"containerPort {p.get('name')}", p.get("containerPort"))
    probes = {}
    for kind in ("startupProbe", "livenessProbe", "readinessProbe"):
        probe = c.get(kind)
        if probe is None:
            continue
        get = probe.get("httpGet") or {}
        probes[kind] = get.get("path")
        ports.add(f"{kind} port {get.get('port')}", resolve(get.get("port")))
        check_path(f"{where} {kind}", get.get("path"), paths)
    check(probes.get("livenessProbe") == LIVE, f"{where}: livenessProbe on {LIVE}", f"on {probes.get('livenessProbe')}")
    check(probes.get("readinessProbe") == READY, f"{where}: readinessProbe on {READY}", f"on {probes.get('readinessProbe')}")
    selector = (spec.get("selector") or {}).get("matchLabels") or {}
    labels = ((spec.get("template") or {}).get("metadata") or {}).get("labels") or {}
    check(selector and all(labels.get(k) == v for k, v in selector.items()), f"{rel}: the selector matches the pod's labels")
    services = objs.get("Service", [])
    check(len(services) == 1, f"{K8S_DIR}: one Service", f"found {len(services)}")
    for srel, svc in services:
        sspec = svc.get("spec") or {}
        check(sspec.get("type", "ClusterIP") == "ClusterIP", f"{srel}: ClusterIP")
        sel = sspec.get("selector") or {}
        check(sel and all(labels.get(k) == v for k, v in sel.items()), f"{srel}: selects the Deployment's pods", f"{sel}")
        for p in sspec.get("ports") or []:
            target = p.get("targetPort", p.get("port"))
            check(not isinstance(target, str) or target in named, f"{srel}: targetPort {target} is a named container port",
                  f"the container names {sorted(named)}")
            ports.add(f"Service targetPort {target}", resolve(target))
    ports.check()

    # Secrets: every key the Deployment uses is in the example, and the files are where sanrld reads them.
    examples = {}
    for srel, sec in objs.get("Secret", []):
        if srel.endswith("secrets.example.yaml"):
            keys = set((sec.get("stringData") or {}).keys()) | set((sec.get("data") or {}).keys())
            examples[(sec.get("metadata") or {}).get("name")] = keys
    check(bool(examples), f"{K8S_DIR}/secrets.example.yaml: holds a Secret")
    used: list[tuple[str, str, str]] = []
    for name, e in env.items():
        ref = ((e or {}).get("valueFrom") or {}).get("secretKeyRef")
        if ref:
            used.append((ref.get("name"), ref.get("key"), f"env {name}"))
    files: dict[str, str] = {}  # path in the container -> what provides it
    volumes = {v.get("name"): v for v in pod.get("volumes") or []}
    for m in c.get("volumeMounts") or []:
        vol = volumes.get(m.get("name")) or {}
        check(bool(vol), f"{where}: volumeMount {m.get('name')} is a volume of the pod")
        sec = vol.get("secret")
        if sec:
            items = sec.get("items")
            if items:
                for it in items:
                    used.append((sec.get("secretName"), it.get("key"), f"volume {m.get('name')}"))
                    files[os.path.join(m.get("mountPath", ""), it.get("path", ""))] = it.get("key")
            else:
                for k in examples.get(sec.get("secretName"), set()):
                    files[os.path.join(m.get("mountPath", ""), k)] = k
    for name, key, by in used:
        check(key in examples.get(name, set()), f"{rel}: Secret {name} key {key} ({by}) is in secrets.example.yaml",
              f"secrets.example.yaml has {sorted(examples.get(name, set()))} in Secret {name}")
    pw = flag_value(args, "db-password-file")
    check(pw in files, f"{where}: --db-password-file {pw} is a mounted Secret file", f"mounted files {sorted(files)}")
    token = os.path.join(SECRETS_DIR, "sanrl_token")
    check(token in files or flag_value(args, "token-file") in files,
          f"{where}: the token is mounted at {token} (the entrypoint adds --token-file)", f"mounted files {sorted(files)}")

    # kustomization: its resources exist, and it does not apply the placeholder Secret.
    kust = docs.get(f"{K8S_DIR}/kustomization.yaml")
    if check(kust is not None, f"{K8S_DIR}/kustomization.yaml parses"):
        res = kust[0].get("resources") or []
        for r in res:
            check(os.path.exists(os.path.join(src, K8S_DIR, r)), f"{K8S_DIR}/kustomization.yaml: resource {r} exists")
        check("deployment.yaml" in res and "service.yaml" in res, f"{K8S_DIR}/kustomization.yaml: has the Deployment and Service")
        check("secrets.example.yaml" not in res, f"{K8S_DIR}/kustomization.yaml: does not apply the placeholder Secret")


# --------------------------------------------------------------------------- Dockerfile, single compose


def check_dockerfile(src: str, known: set[str] | None, paths: set[str] | None) -> None:
    with open(os.path.join(src, DOCKERFILE), encoding="utf-8") as f:
        text = f.read().replace("\\\n", " ")
    cmd = re.search(r"^CMD\s+(\[.*\])\s*$", text, flags=re.M)
    entry = re.search(r"^ENTRYPOINT\s+(\[.*\])\s*$", text, flags=re.M)
    args = json.loads(cmd.group(1)) if cmd else []
    if entry:
        args += re.findall(r"(--[a-z][a-z0-9-]*)", " ".join(json.loads(entry.group(1))))
    check(bool(args), f"{DOCKERFILE}: CMD and ENTRYPOINT found")
    check_flags(f"{DOCKERFILE} CMD and ENTRYPOINT", args, known)
    hc = re.search(r"^HEALTHCHECK\s.*?CMD\s+(\[.*\])\s*$", text, flags=re.M)
    if check(hc is not None, f"{DOCKERFILE}: has a HEALTHCHECK"):
        _, path = healthcheck_target(json.loads(hc.group(1)))
        check_path(f"{DOCKERFILE} HEALTHCHECK", path, paths)


def check_compose_single(compose: dict, known: set[str] | None, paths: set[str] | None) -> None:
    for name, svc in sorted((compose.get("services") or {}).items()):
        if not is_sanrld_service(svc):
            continue
        check_flags(f"{COMPOSE_SINGLE} {name} command", command_list(svc.get("command")), known)
        hc = (svc.get("healthcheck") or {}).get("test")
        if hc is not None:
            check_path(f"{COMPOSE_SINGLE} {name} healthcheck", healthcheck_target(hc)[1], paths)


# --------------------------------------------------------------------------- main


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    sanrld, src = argv[1], argv[2]
    docs = load_yaml_files(src)
    known = help_flags(sanrld)
    paths = openapi_paths(src)
    try:
        nginx = parse_nginx(src)
        check_nginx(nginx)
    except OSError as e:
        fail(f"{NGINX_CONF} is read: {e}")
        nginx = {"servers": [], "listen": [], "text": "", "body": "", "stream": None}
    if COMPOSE_CLUSTER in docs:
        check_compose_cluster(docs[COMPOSE_CLUSTER][0], known, paths, nginx)
    if COMPOSE_SINGLE in docs:
        check_compose_single(docs[COMPOSE_SINGLE][0], known, paths)
    try:
        check_dockerfile(src, known, paths)
    except (OSError, ValueError) as e:
        fail(f"{DOCKERFILE} is read: {e}")
    check_kubernetes(src, docs, known, paths)
    if nginx["text"]:
        run_nginx_t(src, nginx)
    print(f"check_manifests: {passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
