"""Service settings from the environment (pydantic-settings); names are case-insensitive."""

from __future__ import annotations

from functools import lru_cache
from ipaddress import IPv4Network, IPv6Network, ip_network
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

# a list setting from the environment: comma-separated (ALLOWED_HOSTS=a.example,b.example)
CommaList = Annotated[list[str], NoDecode]
#: CIDR networks, comma-separated (WEBHOOK_ALLOWED_NETWORKS=127.0.0.0/8,::1/128)
NetworkList = Annotated[list[IPv4Network | IPv6Network], NoDecode]


class Settings(BaseSettings):
    """Every limit is named in the error message that enforces it (by its variable name)."""

    model_config = SettingsConfigDict(env_file=None, extra="ignore")

    database_url: str = Field(
        "sqlite:///./var/machines.db",
        description="SQLAlchemy URL; SQLite by default (the folder is created)",
    )
    # at most the machine format's caps (LIST_MAX), which bound the work of validation
    max_bodies: int = Field(500, ge=1, le=20_000, description="bodies per machine (≤ 20000)")
    max_elements: int = Field(5000, ge=1, le=100_000, description="elements per machine (≤ 100000)")
    max_response_values: int = Field(
        2_000_000, ge=1, description="samples × DOF of one response (each of q and v)"
    )
    max_t_end: float = Field(600.0, gt=0, description="longest response time span, s")
    max_dense_dof: int = Field(
        1200,
        ge=6,
        description="DOF above which only the lowest third of modes may be asked "
        "for (sparse solver), and no response is computed",
    )
    max_band_points: int = Field(20_000, ge=10, description="frequencies of one FRF")
    max_output_points: int = Field(50, ge=1, description="output or measurement points")
    max_speeds: int = Field(2000, ge=2, description="speed steps of one sweep")
    max_request_bytes: int = Field(2_000_000, ge=1024, description="request body size, bytes")
    max_upload_bytes: int = Field(
        64_000_000, ge=1024, description="measurement upload size (all files of one request), bytes"
    )
    measurement_quota_machine: int = Field(
        2_000_000_000,
        ge=0,
        description="bytes of stored measurements (arrays and files kept) of one machine; "
        "an upload past it is refused with 507",
    )
    measurement_quota_total: int = Field(
        20_000_000_000,
        ge=0,
        description="bytes of stored measurements of all machines together (then 507)",
    )
    max_measured_channels: int = Field(
        1000, ge=1, description="FRFs (response × reference pairs) or time records of one snapshot"
    )
    seed_demo_history: bool = Field(
        True,
        description="with SEED_PRESETS, give the seeded FD-3 a year of snapshots with uploaded "
        "impact tests and running records",
    )
    cache_max_entries: int = Field(2000, ge=0, description="analysis cache rows kept (0: off)")
    cache_max_bytes: int = Field(
        256_000_000, ge=0, description="analysis cache size, bytes of result text (0: off)"
    )
    cache_max_entry_bytes: int = Field(
        8_000_000, ge=0, description="largest result kept in the cache, bytes (larger: not cached)"
    )
    max_response_bytes: int = Field(64_000_000, ge=1024, description="largest response body, bytes")
    max_validation_errors: int = Field(
        50, ge=1, description="validation errors listed in one answer (then a count)"
    )
    # cost budgets: each analysis's cost model (app/services/limits.py) against its budget;
    # one unit ≈ one multiply-add of the dominant dense linear algebra. The defaults allow
    # about 10–30 s of one core of this project's 2-core machine, from measured rates:
    # dense modal 300 DOF ≈ 2 s (7.5e-8 s per DOF³), Campbell 120 DOF ≈ 1.4e-7 s per
    # DOF³·speed, FRF 300 DOF × 1000 points ≈ 3 s, identification ≈ 1e-6 s per unit (FD-3,
    # 16 groups: 1.2 s). ANALYSIS_TIMEOUT_S stops whatever the model underestimates.
    max_cost_modal: float = Field(3e8, gt=0, description="DOF² × modes (dense: DOF³)")
    max_cost_response: float = Field(5e8, gt=0, description="DOF² × (DOF + samples)")
    max_cost_harmonic: float = Field(5e8, gt=0, description="DOF³ × loads")
    max_cost_frf: float = Field(5e8, gt=0, description="DOF² × (DOF + points)")
    max_cost_sweep: float = Field(
        2e8, gt=0, description="DOF³ × speeds × orders (unbalance, zones, Campbell)"
    )
    max_cost_identify: float = Field(
        2e7, gt=0, description="groups × starts × DOF³ (starts = groups + 1)"
    )
    max_cost_condition: float = Field(
        5e8, gt=0, description="DOF³ × (snapshots + 1) (compare, trend)"
    )
    # EMA of the flagship impact test (189 FRFs × 2401 lines to 150 Hz, orders to 80) costs
    # 2.9e9 and takes ~6–10 s on one loaded core: the default allows ~17× that
    max_cost_ema: float = Field(
        5e10, gt=0, description="FRFs × lines × (2 × max order)² (modal estimate)"
    )
    # worker processes: heavy work (cache misses) runs there, never on the event loop
    analysis_workers: int = Field(
        2, ge=0, description="worker processes for analyses (0: in the request's thread)"
    )
    analysis_queue: int = Field(
        8, ge=0, description="analyses waiting for a worker beyond those running (then 503)"
    )
    analysis_queue_wait_s: float = Field(
        10.0, gt=0, description="longest wait for a worker, s (then 503 with Retry-After)"
    )
    analysis_timeout_s: float = Field(
        120.0, gt=0, description="wall-time limit of one analysis, s (its worker is killed)"
    )
    # the default limits of an identified stiffness factor (a stored limit overrides them)
    factor_warning: float = Field(
        0.85, gt=0, le=1, description="default factor limit: warning at or below (0.85: 85 %)"
    )
    factor_alarm: float = Field(
        0.70, gt=0, le=1, description="default factor limit: alarm at or below (0.70: 70 %)"
    )
    # jobs: analyses that answer 202 and run in the background (app/services/jobs.py)
    job_sync_max_cost: float = Field(
        2e7,
        ge=0,
        description="an analysis costing more than this (the limits policy's cost model) "
        "runs as a job: 202 Accepted with Location /api/jobs/{id}",
    )
    job_max_per_key: int = Field(
        10, ge=1, description="jobs one key may have queued or running at once (then 429)"
    )
    job_max_total: int = Field(
        50,
        ge=1,
        description="jobs queued or running at once, all keys together (then 429)",
    )
    job_timeout_s: float = Field(
        3600.0, gt=0, description="wall-time limit of one job's analysis, s (then it fails)"
    )
    job_result_ttl_s: int = Field(
        86400, ge=60, description="how long a finished job and its result are kept, s"
    )
    job_heartbeat_timeout_s: float = Field(
        30.0,
        gt=0,
        description="a local-backend job whose app instance has not reported for this long "
        "reads failed (the instance stopped)",
    )
    redis_url: str | None = Field(
        None,
        description="redis://host:port/db: jobs go to an RQ queue there, run by "
        "`python -m app.worker` processes (unset: a process pool inside the app)",
    )
    analysis_blas_threads: int = Field(
        1,
        ge=1,
        le=256,
        description="BLAS threads of each worker process and of the app process (1: the "
        "processes are the parallelism; more only for a large single analysis on a machine "
        "with idle cores)",
    )
    seed_presets: bool = Field(True, description="seed FD-3 into an empty database at start")
    allowed_hosts: CommaList = Field(
        ["localhost", "127.0.0.1", "testserver"],
        description="Host header values served (port ignored; '*' any, '*.example.com' its "
        "subdomains); others get 400, which defeats DNS rebinding",
    )
    cors_origins: CommaList = Field(
        [], description="origins allowed cross-origin requests (empty: CORS off)"
    )
    public_url: str = Field(
        "http://127.0.0.1:8000", description="base URL printed in the first-start sign-in link"
    )
    session_max_age_s: int = Field(12 * 3600, ge=60, description="lifetime of a browser session, s")
    cookie_secure: bool = Field(
        False, description="mark the session cookies Secure (set it behind HTTPS)"
    )
    key_last_used_resolution_s: float = Field(
        60.0, ge=0, description="a key's last_used_at is written at most once per this, s"
    )
    signin_link_at_start: bool = Field(
        True,
        description="while no key but the local one exists, print a one-time sign-in URL at start",
    )
    signin_start_window_s: float = Field(
        60.0,
        ge=0,
        description="processes starting within this of the first one are one start: the "
        "sign-in links each prints all work; a later start voids them, s",
    )

    # webhooks (app/services/webhooks.py): bounded retries with exponential backoff
    webhook_max_attempts: int = Field(
        5, ge=1, le=20, description="delivery attempts of one event to one hook"
    )
    webhook_backoff_s: float = Field(
        2.0, ge=0, description="wait before the 2nd attempt, s; doubled before each next one"
    )
    webhook_timeout_s: float = Field(5.0, gt=0, description="time a receiver has to answer, s")
    webhook_allowed_networks: NetworkList = Field(
        default_factory=list,
        description="CIDR networks webhooks may reach although refused by default (loopback, "
        "link-local, metadata, reserved, …); the plant-private ranges need no entry",
    )
    webhook_workers: int = Field(
        4, ge=1, le=64, description="delivery threads of one app process (a fixed pool)"
    )
    webhook_poll_s: float = Field(
        2.0, gt=0, le=60, description="how often the outbox is read for deliveries due, s"
    )

    @field_validator("allowed_hosts", "cors_origins", mode="before")
    @classmethod
    def _split(cls, value: object) -> object:
        if isinstance(value, str):
            return [v.strip() for v in value.split(",") if v.strip()]
        return value

    @field_validator("webhook_allowed_networks", mode="before")
    @classmethod
    def _networks(cls, value: object) -> object:
        """CIDRs from a comma-separated string or a list; host bits are masked off."""
        if isinstance(value, str):
            value = [v.strip() for v in value.split(",") if v.strip()]
        if isinstance(value, list):
            return [ip_network(v, strict=False) if isinstance(v, str) else v for v in value]
        return value


@lru_cache
def get_settings() -> Settings:
    return Settings()
