"""The lock files cover every dependency of pyproject.toml, pinned (==) to a version its
specifier allows, with hashes: the image and CI install exactly these."""

from __future__ import annotations

import re
import sys
import tomllib

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from tests.live_server import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?==([^\s;\\]+)", re.M)


def pins(lock: str) -> dict[str, Version]:
    """name → pinned version of every requirement line of a lock file; every requirement
    must be a pin with at least one hash."""
    text = (ROOT / lock).read_text()
    entries = [e for e in re.split(r"\n(?=\S)", text) if e.strip() and not e.startswith("#")]
    out = {}
    for entry in entries:
        m = PIN.match(entry)
        assert m, f"{lock}: not pinned with ==: {entry.splitlines()[0]}"
        assert "--hash=sha256:" in entry, f"{lock}: no hash for {m.group(1)}"
        out[canonicalize_name(m.group(1))] = Version(m.group(3))
    return out


def covered(requirements: list[str], lock: str) -> None:
    pinned = pins(lock)
    for line in requirements:
        req = Requirement(line)
        name = canonicalize_name(req.name)
        assert name in pinned, f"{lock} lacks {req.name} (pyproject.toml: {line})"
        assert req.specifier.contains(pinned[name], prereleases=True), (
            f"{lock} pins {req.name}=={pinned[name]}, outside {req.specifier}"
        )
        for extra in req.extras:  # psycopg[binary] pulls psycopg-binary
            if name == "psycopg":
                assert canonicalize_name(f"psycopg-{extra}") in pinned, (lock, extra)


def test_runtime_lock_covers_the_dependencies():
    covered(PYPROJECT["dependencies"], "requirements.lock")


def test_dev_lock_covers_the_dependencies_and_the_dev_extra():
    covered(PYPROJECT["dependencies"] + PYPROJECT["optional-dependencies"]["dev"],
            "requirements-dev.lock")  # fmt: skip
    # the two locks agree on every package they share
    runtime, dev = pins("requirements.lock"), pins("requirements-dev.lock")
    assert {n: v for n, v in dev.items() if n in runtime} == runtime


def test_the_check_fails_on_an_unpinned_or_missing_dependency(tmp_path, monkeypatch):
    """The checks above can say no: a >= line and an absent package are caught."""
    (tmp_path / "bad.lock").write_text("numpy>=1.26 \\\n    --hash=sha256:00\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    with pytest.raises(AssertionError, match="not pinned"):
        pins("bad.lock")
    (tmp_path / "ok.lock").write_text("numpy==2.0.0 \\\n    --hash=sha256:00\n")
    with pytest.raises(AssertionError, match="lacks scipy"):
        covered(["numpy>=1.26", "scipy>=1.11"], "ok.lock")
    with pytest.raises(AssertionError, match="outside"):
        covered(["numpy>=2.1"], "ok.lock")


def test_compose_runs_two_apps_a_worker_postgresql_and_redis():
    import yaml

    services = yaml.safe_load((ROOT / "compose.yaml").read_text())["services"]
    assert services["app"]["deploy"]["replicas"] == 2
    assert services["worker"]["command"] == ["python", "-m", "app.worker"]
    for name in ("app", "worker"):
        env = services[name]["environment"]
        assert env["DATABASE_URL"].startswith("postgresql+psycopg://")
        assert env["REDIS_URL"].startswith("redis://redis:")
        assert set(services[name]["depends_on"]) == {"db", "redis"}
    assert services["db"]["image"].startswith("postgres:")
    assert services["redis"]["image"].startswith("redis:")
    assert all("healthcheck" in s for s in services.values())


def test_the_image_installs_from_the_lock():
    dockerfile = (ROOT / "Dockerfile").read_text()
    assert "pip install --require-hashes -r requirements.lock" in dockerfile
    assert "pip install ." not in dockerfile
