"""TLS and access control for the Zenoh session (the ``zenoh:`` section's ``tls_*`` / ``acl_*`` keys).

Zenoh's defaults accept any peer that can reach the listener and let it subscribe to, query and
publish on every key. Two independent locks:

* TLS (``tls/HOST:PORT`` endpoints): the listener proves itself with ``tls_certificate_file`` /
  ``tls_private_key_file``; with ``tls_mtls`` it also demands a client certificate signed by
  ``tls_root_ca_file``. Connecting to a ``tls/`` endpoint needs ``tls_root_ca_file``.
* Access control (``access_control: true``): deny by default; allow the listed key expressions only
  to peers on the listed network interfaces (default ``lo``: loopback) or, with mTLS, to peers whose
  certificate common name is listed. A peer on another interface can connect but gets no data,
  cannot query ``config`` and cannot publish into our keys.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

_ACL_MESSAGES = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
]


def uses_tls(endpoints: list[str]) -> bool:
    """True when any endpoint is a ``tls/`` one."""
    return any(ep.startswith("tls/") for ep in endpoints)


def tls_problem(
    listen: list[str], connect: list[str], cert: str | None, key: str | None, root_ca: str | None, mtls: bool
) -> str | None:
    """One line naming the key that a TLS setting is missing or wrong, else None."""
    need: list[tuple[str, str | None]] = []
    if uses_tls(listen):
        need += [("tls_private_key_file", key), ("tls_certificate_file", cert)]
        if mtls:
            need.append(("tls_root_ca_file", root_ca))
    if uses_tls(connect):
        need.append(("tls_root_ca_file", root_ca))
    for name, value in need:
        if value is None:
            return f"zenoh.{name}: a tls/ endpoint needs it (a PEM file path), and it is not set"
        if not Path(value).expanduser().is_file():
            return f"zenoh.{name}: no such file {value!r}"
    return None


def acl_config(key_exprs: list[str], interfaces: list[str], cert_common_names: list[str]) -> dict[str, Any]:
    """Zenoh 1.x ``access_control`` section: deny by default, allow ``key_exprs`` to the listed subjects."""
    subjects: list[dict[str, Any]] = []
    if interfaces:
        subjects.append({"id": "local_interfaces", "interfaces": list(interfaces)})
    if cert_common_names:
        subjects.append({"id": "tls_peers", "cert_common_names": list(cert_common_names)})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": [
            {
                "id": "eyeinsky_keys",
                "messages": _ACL_MESSAGES,
                "flows": ["egress", "ingress"],
                "permission": "allow",
                "key_exprs": list(key_exprs),
            }
        ],
        "subjects": subjects,
        "policies": [{"id": "eyeinsky", "rules": ["eyeinsky_keys"], "subjects": [s["id"] for s in subjects]}],
    }


def apply_security(conf, cfg, prefix: str) -> None:
    """Insert the TLS files and the access-control section of ``cfg`` (a ZenohConfig) into ``conf``."""

    def put(key: str, value: Any) -> None:
        conf.insert_json5(key, json.dumps(value))

    tls = "transport/link/tls/"
    if cfg.tls_certificate_file:
        put(tls + "listen_certificate", str(Path(cfg.tls_certificate_file).expanduser()))
    if cfg.tls_private_key_file:
        put(tls + "listen_private_key", str(Path(cfg.tls_private_key_file).expanduser()))
    if cfg.tls_root_ca_file:
        put(tls + "root_ca_certificate", str(Path(cfg.tls_root_ca_file).expanduser()))
    if cfg.tls_mtls:
        put(tls + "enable_mtls", True)
        # our own certificate doubles as the client certificate on connect endpoints
        if cfg.tls_certificate_file and cfg.tls_private_key_file:
            put(tls + "connect_certificate", str(Path(cfg.tls_certificate_file).expanduser()))
            put(tls + "connect_private_key", str(Path(cfg.tls_private_key_file).expanduser()))
    if cfg.access_control:
        keys = [k.replace("{prefix}", prefix) for k in cfg.acl_key_exprs]
        put("access_control", acl_config(keys, cfg.acl_interfaces, cfg.acl_cert_common_names))
