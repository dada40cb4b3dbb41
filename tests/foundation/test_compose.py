"""docker/compose.yaml and the CLI's service list (services/registry.py) must not drift apart."""

from pathlib import Path

import yaml

from services.registry import SERVICES

COMPOSE = Path(__file__).resolve().parents[2] / "docker" / "compose.yaml"


def _compose() -> dict:
    return yaml.safe_load(COMPOSE.read_text())["services"]


def test_compose_runs_exactly_the_registered_services_plus_redis():
    assert set(_compose()) == set(SERVICES) | {"redis"}


def test_compose_ports_command_and_env_match_each_service_settings():
    compose = _compose()
    for name in SERVICES:
        settings = SERVICES[name].settings()
        svc = compose[name]
        prefix = f"DEXGRASP_{name.upper()}_"
        env = svc["environment"]
        assert svc["command"] == [name]
        assert env[f"{prefix}GRPC_PORT"] == str(settings.grpc_port)
        assert env[f"{prefix}HTTP_PORT"] == str(settings.http_port)
        assert f"{settings.grpc_port}:{settings.grpc_port}" in svc["ports"]
        assert f"{settings.http_port}:{settings.http_port}" in svc["ports"]
        # bound to 0.0.0.0, so the token is mandatory (the settings refuse to start without one)
        assert env[f"{prefix}HOST"] == "0.0.0.0" and f"{prefix}AUTH_TOKEN" in env
        for key in env:
            assert key.startswith(prefix), f"{name}: {key} is not one of its settings"
            assert key[len(prefix):].lower() in type(settings).model_fields, f"{name}: unknown setting {key}"
        health = svc["healthcheck"]["test"]
        assert health[-3:] == [name, "--address", f"127.0.0.1:{settings.grpc_port}"]


def test_compose_starts_each_service_after_what_it_depends_on_and_points_it_there():
    compose = _compose()
    for name, entry in SERVICES.items():
        assert set(compose[name].get("depends_on", {})) - {"redis"} == set(entry.depends_on)
        env = compose[name]["environment"]
        for dependency in entry.depends_on:
            port = SERVICES[dependency].settings().grpc_port
            assert env[f"DEXGRASP_{name.upper()}_{dependency.upper()}"] == f"grpc://{dependency}:{port}"
