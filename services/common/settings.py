"""Service settings: defaults < config file section < environment variables, validated by pydantic.

The file is YAML or JSON named by DEXGRASP_CONFIG, with one section per service (`robot:`, `planner:` ...);
environment variables are DEXGRASP_<SERVICE>_<FIELD>, e.g. DEXGRASP_ROBOT_GRPC_PORT=50061.
"""

from __future__ import annotations

import ipaddress
import json
import os
from pathlib import Path
from typing import Any, ClassVar

import yaml
from pydantic import SecretStr, model_validator
from pydantic.fields import FieldInfo
from pydantic_settings import BaseSettings, PydanticBaseSettingsSource, SettingsConfigDict

CONFIG_ENV = "DEXGRASP_CONFIG"


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class _FileSection(PydanticBaseSettingsSource):
    """The settings class's section of the DEXGRASP_CONFIG file."""

    def __call__(self) -> dict[str, Any]:
        path = os.environ.get(CONFIG_ENV)
        if not path:
            return {}
        file = Path(path)
        if not file.is_file():
            raise FileNotFoundError(f"{CONFIG_ENV}={path}: no such file")
        text = file.read_text()
        data = json.loads(text) if file.suffix == ".json" else yaml.safe_load(text)
        section = (data or {}).get(self.settings_cls.service_name, {})
        if not isinstance(section, dict):
            raise ValueError(f"{path}: section {self.settings_cls.service_name!r} must be a mapping")
        return section

    def get_field_value(self, field: FieldInfo, field_name: str) -> tuple[Any, str, bool]:  # required by the ABC
        return None, field_name, False


class ServiceSettings(BaseSettings):
    """Fields every service has; each service subclasses it with its own name, ports and options."""

    service_name: ClassVar[str] = "service"
    model_config = SettingsConfigDict(extra="forbid", validate_default=True)

    host: str = "127.0.0.1"
    grpc_port: int = 0
    http_port: int = 0  # 0: no HTTP side
    auth_token: SecretStr | None = None
    max_message_mb: int = 64  # camera frames are MBs; gRPC's 4 MB default breaks on a 640×480 pair
    workers: int = 8
    shutdown_grace_s: float = 5.0
    log_level: str = "INFO"
    log_format: str = "json"  # "json" or "text"
    tls_cert: Path | None = None
    tls_key: Path | None = None

    @classmethod
    def settings_customise_sources(cls, settings_cls, init_settings, env_settings, dotenv_settings,
                                   file_secret_settings):
        return init_settings, env_settings, _FileSection(settings_cls)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls.model_config = {**cls.model_config, "env_prefix": f"DEXGRASP_{cls.service_name.upper()}_"}

    @model_validator(mode="after")
    def _check(self) -> "ServiceSettings":
        if not is_loopback(self.host) and self.auth_token is None:
            raise ValueError(f"host {self.host!r} is not a loopback address: set an auth token "
                             f"(DEXGRASP_{self.service_name.upper()}_AUTH_TOKEN) before exposing the service")
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("tls_cert and tls_key go together")
        if self.log_format not in ("json", "text"):
            raise ValueError(f"log_format must be 'json' or 'text', got {self.log_format!r}")
        return self

    @property
    def max_message_bytes(self) -> int:
        return self.max_message_mb * 1024 * 1024

    def describe(self) -> str:
        """One line per setting, secrets masked, for the start-up log."""
        return ", ".join(f"{k}={'***' if k == 'auth_token' and v else v}" for k, v in self.model_dump().items())
