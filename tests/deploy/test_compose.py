"""compose.yaml and the Dockerfile without Docker (this machine has a Docker client, no
engine): the strongest evidence short of ``docker compose up``.

1. **Schema.** compose.yaml, parsed as Compose parses it (YAML anchors and merge keys
   resolved by ``yaml.safe_load``), validates against the Compose Specification's JSON
   schema (validator: jsonschema-rs, Draft 7); a broken copy does not.
2. **Static wiring.** nginx's upstream is the app service on the port the image's CMD
   listens on and EXPOSEs; nginx lets the app refuse its own over-large bodies and time out
   its own analyses; every COPY source of the Dockerfile exists and is not excluded by
   .dockerignore; the database URL's credentials are the db service's; the db healthcheck
   goes over TCP; the image's HEALTHCHECK is the app service's.
3. **Rehearsal.** The image's files (the Dockerfile's COPYs, into a folder standing in for
   its WORKDIR /srv) run with the services' own commands (the Dockerfile's CMD for the app,
   ``command`` for the worker) and environments (the Dockerfile's ENV, then compose.yaml's),
   rewritten only where a container differs from a local process: ``db:5432`` → a test
   PostgreSQL (an empty database ``mv`` owned by role ``mv``, as the postgres image makes
   from POSTGRES_*), ``redis:6379`` → a test Redis, uvicorn's ``--host 0.0.0.0 --port 8000``
   → 127.0.0.1 and a free port per replica. ``deploy.replicas`` apps and one worker start
   together on the empty database (as on a first ``up``); every healthcheck ``test`` but
   nginx's exits 0; any sign-in link printed works; README's key command works (run as
   ``docker compose run`` would, in an app container); a job asked for on replica 1 is
   followed and fetched on replica 2, run by the worker process; each process stops by
   itself on SIGTERM, gracefully (within Docker's 10 s grace period on a quiet machine;
   the time is printed, not asserted); nothing is written into /srv (root-owned in
   the image, the processes run as ``app``).

Not shown: the image itself (its build, Debian's python:3.11-slim, pip installing the lock
there: the rehearsal runs in the project's venv, the dev lock's superset of the same
versions), nginx (not run: its configuration is only read), Docker's DNS and networks,
volumes and restart policies.

``tests/data/compose-spec.json`` is ``schema/compose-spec.json`` of
https://github.com/compose-spec/compose-spec, unchanged, at commit
170098ba07d9f53c383a41bfd4c5166b0a4529a6 (the file last changed in a08f8d51, 2025-10-28);
Copyright 2020 The Compose Specification Authors, Apache License 2.0 (its text beside it,
``compose-spec.LICENSE``). It allows strings wherever Compose interpolates ``${VAR}``, so
e.g. ``replicas: "two"`` passes it: the rehearsal, which starts ``replicas`` processes, is
what catches that.
"""

from __future__ import annotations

import copy
import fnmatch
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import httpx
import jsonschema_rs
import numpy as np
import pytest
import yaml  # type: ignore[import-untyped, unused-ignore]
from sqlalchemy.engine import make_url

from app.config import Settings
from app.dynamics import load_preset, modal_analysis, preset_dict
from tests.live_server import ROOT, SIGNIN_URL, free_port, poll, stop_server
from tests.pg_server import PgServer, find_bin
from tests.redis_server import redis_server

SCHEMA = ROOT / "tests" / "data" / "compose-spec.json"
#: What nginx forwards as Host (``proxy_set_header Host $host``: the client's host name,
#: no port) for a browser on PUBLIC_URL http://localhost:8000.
NGINX_HOST = "localhost"
#: Docker's default grace period between SIGTERM and SIGKILL (``docker compose stop``), s.
STOP_GRACE_S = 10.0
#: Longest wait for a process to answer or a job to finish (a shared, loaded 2-core box).
TIMEOUT_S = 120.0


# ------------------------------------------------------------------------- the two files


def compose() -> dict[str, Any]:
    """compose.yaml as Compose reads it: anchors, aliases and ``<<`` merge keys resolved."""
    doc: dict[str, Any] = yaml.safe_load((ROOT / "compose.yaml").read_text())
    return doc


def interpolated(text: str) -> str:
    """``text`` after Compose's interpolation, for a file that uses none: ``$$`` is a
    literal ``$`` (any other ``$`` would be a variable)."""
    assert "$" not in text.replace("$$", ""), text
    return text.replace("$$", "$")


def dockerfile() -> list[tuple[str, str]]:
    """The Dockerfile's instructions, (KEYWORD, arguments), continuation lines joined and
    comments dropped (as BuildKit reads them)."""
    instructions, pending = [], ""
    for line in (ROOT / "Dockerfile").read_text().splitlines():
        text = line.strip()
        if text.startswith("#") or (not text and not pending):
            continue
        if text.endswith("\\"):
            pending += text[:-1] + " "
            continue
        keyword, _, args = (pending + text).partition(" ")
        instructions.append((keyword.upper(), args.strip()))
        pending = ""
    assert not pending, "the Dockerfile ends inside a continued line"
    return instructions


def instruction(keyword: str) -> list[str]:
    return [args for kw, args in dockerfile() if kw == keyword]


def image_env() -> dict[str, str]:
    """The image's ENV (``KEY=value`` pairs)."""
    env: dict[str, str] = {}
    for args in instruction("ENV"):
        for pair in shlex.split(args):
            key, sep, value = pair.partition("=")
            assert sep, f"ENV {pair!r}: the KEY=value form only"
            env[key] = value
    return env


def image_cmd() -> list[str]:
    (cmd,) = instruction("CMD")
    argv: list[str] = json.loads(cmd)  # the exec form: no shell between Docker and uvicorn
    return argv


def image_copies() -> list[tuple[list[str], str]]:
    """Each COPY's (sources, destination)."""
    copies = []
    for args in instruction("COPY"):
        words = shlex.split(args)
        assert not any(w.startswith("--") for w in words), f"COPY {args}: no flags expected"
        copies.append((words[:-1], words[-1]))
    return copies


def dockerignore() -> list[str]:
    """.dockerignore's patterns (exclusions only: ``ignored`` does not read ``!`` ones)."""
    lines = (ROOT / ".dockerignore").read_text().splitlines()
    patterns = [ln.strip() for ln in lines if ln.strip() and not ln.startswith("#")]
    assert not any(p.startswith("!") for p in patterns), patterns
    return patterns


def ignored(path: str) -> bool:
    """Whether .dockerignore keeps ``path`` (relative to the context) out of the build
    context: a pattern matching it or one of its parent folders."""
    parts = Path(path).parts
    prefixes = ["/".join(parts[: i + 1]) for i in range(len(parts))]
    for pattern in dockerignore():
        if pattern.startswith("**/"):
            if any(fnmatch.fnmatchcase(part, pattern[3:]) for part in parts):
                return True
        elif any(fnmatch.fnmatchcase(p, pattern) for p in prefixes):
            return True
    return False


def argv_of(test: list[str]) -> list[str]:
    """The command a healthcheck ``test`` runs: CMD exec'd, CMD-SHELL through ``sh -c``."""
    kind, *rest = test
    if kind == "CMD":
        return rest
    assert kind == "CMD-SHELL" and len(rest) == 1, test
    return ["sh", "-c", rest[0]]


def seconds(duration: str) -> float:
    """A Compose duration ('5s', '1m30s', '500ms') in s."""
    units = {"h": 3600.0, "m": 60.0, "s": 1.0, "ms": 1e-3, "us": 1e-6}
    parts = re.findall(r"(\d+(?:\.\d+)?)(ms|us|h|m|s)", duration)
    assert parts and "".join(n + u for n, u in parts) == duration, duration
    return sum(float(n) * units[u] for n, u in parts)


# ---------------------------------------------------------------------------- the schema


@pytest.fixture(scope="module")
def validator() -> Any:
    schema = json.loads(SCHEMA.read_text())
    assert schema["$schema"] == "https://json-schema.org/draft-07/schema"
    return jsonschema_rs.Draft7Validator(schema)


def errors(validator: Any, doc: dict[str, Any]) -> list[str]:
    return [
        f"{'/'.join(map(str, e.instance_path))}: {e.message}" for e in validator.iter_errors(doc)
    ]


def test_compose_yaml_is_valid_by_the_compose_schema(validator: Any) -> None:
    doc = compose()
    assert errors(validator, doc) == []
    # what was validated is the file with its merge keys resolved: the services hold the
    # shared block's settings
    for name in ("app", "worker"):
        assert doc["services"][name]["environment"] == doc["x-app"]["environment"]
        assert doc["services"][name]["depends_on"] == doc["x-app"]["depends_on"]


def _misspelt_environment(doc: dict[str, Any]) -> None:
    app = doc["services"]["app"]
    app["enviroment"] = app.pop("environment")


def _unknown_condition(doc: dict[str, Any]) -> None:
    doc["services"]["proxy"]["depends_on"]["app"]["condition"] = "service_ready"


def _replicas_as_a_list(doc: dict[str, Any]) -> None:
    doc["services"]["app"]["deploy"]["replicas"] = [2]


def _misspelt_healthcheck_key(doc: dict[str, Any]) -> None:
    doc["services"]["db"]["healthcheck"]["intervall"] = "5s"


@pytest.mark.parametrize(
    "breakage, where, says",
    [
        (_misspelt_environment, "services/app", "'enviroment' was unexpected"),
        (_unknown_condition, "services/proxy/depends_on", "service_ready"),
        (_replicas_as_a_list, "services/app/deploy/replicas", "is not of types"),
        (_misspelt_healthcheck_key, "services/db/healthcheck", "'intervall' was unexpected"),
    ],
)
def test_the_schema_rejects_a_broken_compose_file(
    validator: Any, breakage: Callable[[dict[str, Any]], None], where: str, says: str
) -> None:
    doc = copy.deepcopy(compose())
    breakage(doc)
    found = errors(validator, doc)
    assert found, "the broken file passed"
    assert any(e.startswith(f"{where}: ") and says in e for e in found), found


# ----------------------------------------------------------------------- static wiring


def test_nginx_forwards_to_the_app_service_on_the_port_the_image_serves() -> None:
    doc = compose()
    conf = interpolated(doc["configs"]["nginx"]["content"])
    (upstream,) = re.findall(r"upstream\s+(\S+)\s*\{\s*server\s+([^:\s;]+):(\d+)\s*;\s*\}", conf)
    name, host, port = upstream
    assert set(re.findall(r"proxy_pass\s+http://([^;/\s]+)\s*;", conf)) == {name}
    assert "proxy_set_header Host $host;" in conf  # the client's host, checked by the app
    assert host == "app" and host in doc["services"]  # Docker's DNS: every replica of it
    cmd = image_cmd()
    assert cmd[cmd.index("--port") + 1] == port
    assert cmd[cmd.index("--host") + 1] == "0.0.0.0"  # reachable from the proxy's container
    assert instruction("EXPOSE") == [port]
    # the proxy listens where its port mapping and its healthcheck expect it
    proxy = doc["services"]["proxy"]
    (listen,) = re.findall(r"listen\s+(\d+)\s*;", conf)
    assert [p.split(":")[-1] for p in proxy["ports"]] == [listen]
    assert f"http://127.0.0.1:{listen}/api/health" in proxy["healthcheck"]["test"]
    assert proxy["configs"] == [{"source": "nginx", "target": "/etc/nginx/conf.d/default.conf"}]
    # nginx's Host (PUBLIC_URL's host) and the healthchecks' 127.0.0.1 are allowed hosts
    env = doc["services"]["app"]["environment"]
    allowed = env["ALLOWED_HOSTS"].split(",")
    assert httpx.URL(env["PUBLIC_URL"]).host == NGINX_HOST
    assert {NGINX_HOST, "127.0.0.1"} <= set(allowed)


def test_nginx_logs_no_key() -> None:
    """The proxy's access log format names the path without its query (no $request, $args,
    $request_uri, $query_string, nor the Referer), so /login?key=… leaves no key there,
    and /login's error log (which quotes a failed request's line) keeps only crit."""
    conf = interpolated(compose()["configs"]["nginx"]["content"])
    ((name, fmt),) = re.findall(r"log_format\s+(\S+)\s+((?:'[^']*'\s*)+);", conf)
    assert "$uri" in fmt and "$request_method" in fmt
    for leaky in (
        "$request ",
        '$request"',
        "$request_uri",
        "$args",
        "$query_string",
        "$http_referer",
    ):
        assert leaky not in fmt, leaky
    assert re.findall(r"access_log\s+(\S+)\s+(\S+)\s*;", conf) == [
        ("/var/log/nginx/access.log", name)
    ]
    (login,) = re.findall(r"location\s+=\s+/login\s*\{([^}]*)\}", conf)
    assert re.search(r"error_log\s+\S+\s+crit\s*;", login)
    assert "proxy_pass http://app;" in login and "proxy_set_header Host $host;" in login


def setting(env: dict[str, Any], name: str) -> float:
    """The app's setting ``name`` in ``env``: its value there, else the default."""
    return float(env.get(name.upper(), Settings.model_fields[name].default))


def test_nginx_lets_the_app_answer_every_request_itself() -> None:
    """nginx refuses no body and times out no request that the app would serve or refuse
    itself (413 or 503 in its error format, not nginx's HTML page)."""
    doc = compose()
    conf = interpolated(doc["configs"]["nginx"]["content"])
    env = doc["services"]["app"]["environment"]
    ((size, unit),) = re.findall(r"client_max_body_size\s+(\d+)([kKmMgG]?)\s*;", conf)
    body_limit = int(size) * {"": 1, "k": 2**10, "m": 2**20, "g": 2**30}[unit.lower()]
    largest = max(setting(env, "max_request_bytes"), setting(env, "max_upload_bytes"))
    assert body_limit >= largest, (body_limit, largest)
    (read_timeout,) = re.findall(r"proxy_read_timeout\s+(\S+)\s*;", conf)
    slowest = setting(env, "analysis_queue_wait_s") + setting(env, "analysis_timeout_s")
    assert seconds(read_timeout) > slowest, (read_timeout, slowest)


def test_the_db_healthcheck_connects_over_tcp() -> None:
    """On a fresh volume the postgres image initialises through a server on the Unix
    socket only: a check over the socket passes before the apps can connect
    (docker-library/postgres#880), one over TCP only once the real server listens."""
    test = compose()["services"]["db"]["healthcheck"]["test"]
    argv = shlex.split(argv_of(test)[-1]) if test[0] == "CMD-SHELL" else argv_of(test)
    assert argv[0] == "pg_isready"
    host = argv[argv.index("-h") + 1] if "-h" in argv else None
    assert host in ("127.0.0.1", "localhost"), argv


def test_every_path_the_dockerfile_copies_is_in_the_build_context() -> None:
    copies = image_copies()
    assert copies, "the Dockerfile copies nothing"
    for sources, _ in copies:
        for source in sources:
            assert (ROOT / source).exists(), f"COPY {source}: not in the repository"
            assert not ignored(source), f"COPY {source}: excluded by .dockerignore"
    # the checker can say no
    assert ignored(".venv") and ignored("app/__pycache__") and ignored("var/machines.db")


def test_the_database_url_is_the_db_service_s_database() -> None:
    doc = compose()
    db = doc["services"]["db"]["environment"]
    for name in ("app", "worker"):
        url = make_url(doc["services"][name]["environment"]["DATABASE_URL"])
        assert url.drivername == "postgresql+psycopg"
        assert (url.host, url.port) == ("db", 5432)  # the service, on postgres' own port
        # the rehearsal's server trusts any password: the credentials are checked here
        assert (url.username, url.password, url.database) == (
            db["POSTGRES_USER"], db["POSTGRES_PASSWORD"], db["POSTGRES_DB"],
        )  # fmt: skip
        redis = httpx.URL(doc["services"][name]["environment"]["REDIS_URL"])
        assert (redis.host, redis.port) == ("redis", 6379)


def test_redis_keeps_its_queue_across_a_restart() -> None:
    """An append-only file on a named volume: queued jobs survive a Redis restart (the
    restart itself is tests/api/test_outages.py, on a real redis-server)."""
    redis = compose()["services"]["redis"]
    command = redis["command"]
    assert command[0] == "redis-server"
    assert command[command.index("--appendonly") + 1] == "yes"
    (volume,) = redis["volumes"]
    name, _, path = volume.partition(":")
    assert path == "/data" and name in compose()["volumes"]


def test_the_image_healthcheck_is_the_app_service_s() -> None:
    (healthcheck,) = instruction("HEALTHCHECK")
    _, _, command = healthcheck.partition(" CMD ")
    assert compose()["services"]["app"]["healthcheck"]["test"] == ["CMD", *shlex.split(command)]


# ---------------------------------------------------------------------------- rehearsal


@dataclass
class Process:
    """A service's process: its command, environment and output file."""

    name: str
    proc: subprocess.Popen[bytes]
    env: dict[str, str]
    log: Path

    def output(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""


def _context_ignore(folder: str, names: list[str]) -> list[str]:
    """copytree's ``ignore``: the names in ``folder`` that .dockerignore leaves out."""
    relative = Path(folder).relative_to(ROOT)
    return [n for n in names if ignored(str(relative / n))]


def stage_image(srv: Path) -> None:
    """The image's WORKDIR: the Dockerfile's COPYs into ``srv`` (a folder's contents into
    the destination, a file into a destination ending in /), .dockerignore applied."""
    (workdir,) = instruction("WORKDIR")
    assert workdir == "/srv"
    srv.mkdir()
    for sources, dest in image_copies():
        for source in sources:
            if (ROOT / source).is_dir():
                shutil.copytree(ROOT / source, srv / dest, ignore=_context_ignore)
            elif dest.endswith("/"):
                shutil.copy2(ROOT / source, srv / dest / Path(source).name)
            else:
                shutil.copy2(ROOT / source, srv / dest)


def tree(folder: Path) -> dict[str, tuple[int, int]]:
    """Every file under ``folder``: (size, mtime ns) by relative path."""
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def rewrite_hosts(value: str, hosts: dict[str, str], services: set[str]) -> str:
    """``value`` with each ``service:port`` of ``hosts`` (after ``@`` or ``//``) replaced;
    no other service name may remain as a host."""
    pattern = "|".join(re.escape(h) for h in hosts)
    value = re.sub(rf"(?<=[@/])({pattern})(?=[/?]|$)", lambda m: hosts[m.group(1)], value)
    left = [s for s in services if re.search(rf"(?:@|//){re.escape(s)}[:/]", value)]
    assert not left, f"{value}: still names the service(s) {left}"
    return value


def service_env(service: dict[str, Any], hosts: dict[str, str], home: Path) -> dict[str, str]:
    """A container's environment: a minimal base (the venv's interpreter and PostgreSQL's
    tools on PATH), the image's ENV, then the service's own, hosts rewritten."""
    environment = service["environment"]
    assert isinstance(environment, dict)
    services = set(compose()["services"])
    path = [str(Path(sys.executable).parent), str(Path(find_bin("pg_isready")).parent)]
    base = {"PATH": os.pathsep.join([*path, "/usr/bin", "/bin"]), "HOME": str(home)}
    base["LANG"] = "C.UTF-8"
    own = {k: rewrite_hosts(str(v), hosts, services) for k, v in environment.items()}
    return base | image_env() | own


@contextmanager
def role_and_database(pg: PgServer, user: str, password: str, name: str) -> Iterator[None]:
    """What the postgres image makes of POSTGRES_USER/PASSWORD/DB: a superuser and an
    empty database it owns; both dropped after."""
    pg.execute(f"CREATE ROLE \"{user}\" LOGIN SUPERUSER PASSWORD '{password}'")
    try:
        pg.execute(f'CREATE DATABASE "{name}" OWNER "{user}"')
        try:
            yield
        finally:
            pg.drop_database(name)
    finally:
        pg.execute(f'DROP ROLE IF EXISTS "{user}"')


def start(name: str, argv: list[str], env: dict[str, str], cwd: Path, logs: Path) -> Process:
    """``argv`` in its own process group (its children with it), output to a file."""
    log = logs / f"{name}.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            argv, env=env, cwd=cwd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )
    return Process(name, proc, env, log)


def stopped(proc: subprocess.Popen[bytes]) -> bool:
    return proc.poll() is not None


def answers(base: str) -> bool:
    try:
        return httpx.get(f"{base}/api/health", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def run_healthcheck(healthcheck: dict[str, Any], argv: list[str], env: dict[str, str],
                    cwd: Path) -> subprocess.CompletedProcess[str]:  # fmt: skip
    """The check as Docker runs it: each attempt within ``timeout``, healthy at the first
    exit 0, unhealthy after ``retries`` failures; the last attempt's outcome."""
    done = subprocess.CompletedProcess(argv, -1, "", "")
    for _ in range(int(healthcheck.get("retries", 3))):
        try:
            done = subprocess.run(argv, env=env, cwd=cwd, capture_output=True, text=True,
                                  timeout=seconds(healthcheck.get("timeout", "30s")))  # fmt: skip
        except subprocess.TimeoutExpired:
            continue
        if done.returncode == 0:
            break
    return done


def readme_key_command() -> list[str]:
    """README's command for the first key, as run in a one-off app container."""
    (command,) = re.findall(
        r"`docker compose run --rm app ([^`]+)`", (ROOT / "README.md").read_text()
    )
    return shlex.split(command)


def test_rehearsal_replicas_and_a_worker_from_the_compose_file(
    pg: PgServer, tmp_path: Path
) -> None:
    doc = compose()
    services = doc["services"]
    app, worker, db = services["app"], services["worker"], services["db"]
    replicas = app["deploy"]["replicas"]
    assert isinstance(replicas, int) and replicas >= 2  # two, to show they share the work
    srv, logs = tmp_path / "srv", tmp_path / "logs"
    logs.mkdir()
    stage_image(srv)
    before = tree(srv)
    pg_env = db["environment"]
    procs: list[Process] = []
    with ExitStack() as stack:
        redis_url = stack.enter_context(redis_server())
        redis_port = httpx.URL(redis_url).port
        stack.enter_context(role_and_database(
            pg, pg_env["POSTGRES_USER"], pg_env["POSTGRES_PASSWORD"], pg_env["POSTGRES_DB"]
        ))  # fmt: skip
        hosts = {"db:5432": f"127.0.0.1:{pg.port}", "redis:6379": f"127.0.0.1:{redis_port}"}

        def stop_all() -> None:
            for p in procs:
                stop_server(p.proc, kill=True)  # a no-op for one already stopped

        stack.callback(stop_all)
        # every service at once, as `docker compose up` starts them once db and redis are
        # healthy: the replicas race to migrate and seed the empty database
        cmd = image_cmd()
        ports = [free_port() for _ in range(replicas)]
        for i, port in enumerate(ports, start=1):
            argv = list(cmd)
            argv[argv.index("--host") + 1] = "127.0.0.1"
            argv[argv.index("--port") + 1] = str(port)
            env = service_env(app, hosts, tmp_path)
            procs.append(start(f"app-{i}", argv, env, srv, logs))
        procs.append(start("worker", worker["command"], service_env(worker, hosts, tmp_path),
                           srv, logs))  # fmt: skip
        apps, work = procs[:replicas], procs[replicas]
        try:
            _exercise(doc, apps, ports, work, srv, redis_url, redis_port)
            # `docker compose stop`: SIGTERM to each container's PID 1 (SIGKILL after Docker's
            # grace period). Each must stop by itself: the exit codes below say it did so
            # gracefully. How soon is not asserted (a time, on a shared machine); on a quiet
            # one each stops well within STOP_GRACE_S, printed here
            t0 = time.monotonic()
            for p in procs:
                p.proc.send_signal(signal.SIGTERM)
            for p in procs:
                poll(partial(stopped, p.proc), f"{p.name} to stop on SIGTERM", TIMEOUT_S)
                print(f"{p.name} stopped {time.monotonic() - t0:.2f} s after SIGTERM")
        except BaseException:
            for p in procs:  # shown by pytest with the failure
                print(f"----- {p.name} (exit {p.proc.poll()})\n{p.output()}")
            raise
    # a graceful stop: uvicorn finishes its shutdown, then re-raises the SIGTERM it caught
    # (exit 143 in Docker's terms); the RQ worker's warm shutdown exits 0
    for p in apps:
        assert p.proc.returncode == -signal.SIGTERM, (p.name, p.proc.returncode, p.output())
        assert "Application shutdown complete." in p.output(), p.output()
    assert work.proc.returncode == 0, work.output()
    # the image's /srv is root's and the processes run as `app`: they must write nothing
    # there (the database is PostgreSQL; PYTHONDONTWRITEBYTECODE from the image)
    assert tree(srv) == before


def _exercise(doc: dict[str, Any], apps: list[Process], ports: list[int], work: Process,
              srv: Path, redis_url: str, redis_port: int | None) -> None:  # fmt: skip
    """The checks of the rehearsal, on the running processes."""
    from redis import Redis
    from rq import Worker
    from rq.job import Job

    services = doc["services"]
    bases = [f"http://127.0.0.1:{port}" for port in ports]
    for p, base in zip(apps, bases, strict=True):
        poll(partial(answers, base), f"{p.name} to answer", TIMEOUT_S, p.proc)
    # each replica printed its one-time sign-in link, and each opens a session wherever
    # nginx sends it (a replica's start does not void the other's)
    links = [link for p in apps for link in SIGNIN_URL.findall(p.output())]
    assert len(links) == len(apps), [p.output()[-2000:] for p in apps]
    # the link's page, then its Sign in button: the key in a POST body, with the Origin of
    # the page as the browser saw it (PUBLIC_URL: nginx passes the Host without its port)
    public = services["app"]["environment"]["PUBLIC_URL"]
    for link in links:
        url = httpx.URL(link)
        shown = httpx.get(f"{bases[0]}{url.raw_path.decode()}", headers={"Host": NGINX_HOST})
        assert shown.status_code == 200 and "local user" in shown.text, f"{link}: void"
        key = url.params["key"]
        headers = {"Host": NGINX_HOST, "Origin": public}
        r = httpx.post(f"{bases[0]}/login", data={"key": key}, headers=headers)
        assert r.status_code == 303, f"{link}: {r.status_code}, void"
    # the image's code is what runs: `app` imported from /srv, not from the repository
    probe = subprocess.run(
        ["python", "-c", "import app.main; print(app.main.__file__)"],
        env=apps[0].env, cwd=srv, capture_output=True, text=True, check=True, timeout=60,
    )  # fmt: skip
    assert Path(probe.stdout.strip()) == srv / "app" / "main.py"
    assert all(Path(f"/proc/{p.proc.pid}/cwd").resolve() == srv for p in [*apps, work])

    # every healthcheck of the file, but nginx's (not run), exits 0
    for p, port in zip(apps, ports, strict=True):
        check = services["app"]["healthcheck"]
        argv = [a.replace("http://127.0.0.1:8000/", f"http://127.0.0.1:{port}/")
                for a in argv_of(check["test"])]  # fmt: skip
        assert argv != argv_of(check["test"]), "the app's healthcheck URL was not rewritten"
        done = run_healthcheck(check, argv, p.env, srv)
        assert done.returncode == 0, (p.name, done.stdout, done.stderr)
    check = services["worker"]["healthcheck"]
    done = run_healthcheck(check, argv_of(check["test"]), work.env, srv)
    assert done.returncode == 0, ("worker", done.stdout, done.stderr)
    # pg_isready: libpq's PGHOST and PGPORT stand for the container's own server (the
    # check's -h 127.0.0.1 wins over PGHOST, and is where the test server listens too)
    check = services["db"]["healthcheck"]
    db_url = make_url(work.env["DATABASE_URL"])
    db_env = {"PATH": work.env["PATH"], "PGHOST": str(db_url.host), "PGPORT": str(db_url.port)}
    done = run_healthcheck(check, argv_of(check["test"]), db_env, srv)
    assert done.returncode == 0, ("db", done.stdout, done.stderr)
    check = services["redis"]["healthcheck"]
    cli, *rest = argv_of(check["test"])
    done = run_healthcheck(check, [cli, "-p", str(redis_port), *rest], work.env, srv)
    assert done.returncode == 0 and done.stdout.strip() == "PONG", ("redis", done.stdout)

    redis = Redis.from_url(redis_url)
    try:
        # the worker registered with Redis under its own pid
        registered = poll(
            lambda: {w.name: w for w in Worker.all(connection=redis) if w.pid == work.proc.pid},
            "the worker to register with Redis", TIMEOUT_S, work.proc,
        )  # fmt: skip
        # the first key, by README's command in a one-off app container
        key = subprocess.run(readme_key_command(), env=apps[0].env, cwd=srv,
                             capture_output=True, text=True, check=True, timeout=120)  # fmt: skip
        auth = {"Authorization": f"Bearer {key.stdout.strip()}", "Host": NGINX_HOST}
        fd3 = {"machine": preset_dict("fd3")}
        with httpx.Client(headers=auth, timeout=60) as http:
            # the Host sent is the one checked (a host not in ALLOWED_HOSTS is refused)
            other = http.get(f"{bases[0]}/api/jobs/x", headers={"Host": "elsewhere.example"})
            assert other.status_code == 400, other.text
            r = http.post(f"{bases[0]}/api/analysis/modal", json=fd3,
                          headers={"Prefer": "respond-async"})  # fmt: skip
            assert r.status_code == 202, r.text
            assert r.headers["Preference-Applied"] == "respond-async"
            location = r.headers["Location"]
            job_id = r.json()["id"]
            assert location == f"/api/jobs/{job_id}"
            final = poll(
                lambda: (s := http.get(f"{bases[1]}{location}").json())["state"]
                in ("done", "failed", "cancelled") and s,
                "the job to finish, seen on replica 2", TIMEOUT_S, work.proc,
            )  # fmt: skip
            assert final["state"] == "done", final
            result = http.get(f"{bases[1]}{final['result_url']}")
            assert result.status_code == 200, result.text
            # byte for byte the synchronous answer, computed by replica 1's own pool
            sync = http.post(f"{bases[0]}/api/analysis/modal", json=fd3)
            assert sync.status_code == 200 and result.text == sync.text
        # and the analysis itself: FD-3's natural frequencies from the core, here
        reference = modal_analysis(load_preset("fd3")).to_dict()
        expected = [m["frequency_hz"] for m in reference["modes"]]
        got = [m["frequency_hz"] for m in result.json()["modes"]]
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)
        # run by the worker process: the RQ job names it, and its horse is none of the apps
        job = Job.fetch(job_id, connection=redis)
        assert job.worker_name in registered, (job.worker_name, list(registered))
        runner = registered[job.worker_name]
        runner.refresh()
        assert runner.successful_job_count == 1
        horse = int(job.get_meta(refresh=True)["pid"])
        assert horse not in {p.proc.pid for p in [*apps, work]}
    finally:
        redis.close()
