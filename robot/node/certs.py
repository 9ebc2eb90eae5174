"""Certificates for Zenoh's mutual TLS: one CA, one certificate per role (``pneuma certs --out DIR``).

The router's access control names its subjects by certificate common name (Zenoh's
``cert_common_names``), so the common name *is* the role: ``router``, ``console``, ``monitor``,
``robot-<id>``, ``script-<name>``. A directory holds ``ca.pem`` (and ``ca.key``, which only issuing
needs: keep it off the robots' hosts), and ``<role>.pem`` with ``<role>.key`` for every role; keys are
written 0600 in a 0700 directory. Every command's ``--certs DIR`` reads ``ca.pem`` and its role's pair.

ECDSA P-256 keys (rustls, Zenoh's TLS, takes them in PKCS#8), SHA-256 signatures. Every certificate
names its role, this host, loopback and any ``--host`` given: a TLS client checks the name it dialled
against the listener's (Zenoh's ``verify_name_on_connect``), the router's or a robot listening itself.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import socket
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pneuma.robot.protocol import check_robot_id

CA_DAYS = 3650
"""Ten years: the CA outlives every certificate it signs, and is replaced by making a new directory."""
ROLE_DAYS = 825
"""The longest validity browsers and most TLS stacks accept for a leaf certificate."""
FIXED_ROLES = ("router", "console", "monitor")
ROBOT_PREFIX = "robot-"
SCRIPT_PREFIX = "script-"


class CertError(ValueError):
    """A certificate directory or role that cannot be used, with what would be valid."""


@dataclass(frozen=True)
class RoleFiles:
    """What a Zenoh session of one role needs for mutual TLS: the CA, its certificate and key."""

    role: str
    ca: Path
    cert: Path
    key: Path


def check_role(role: str) -> str:
    """``router``, ``console``, ``monitor``, ``robot-<id>`` or ``script-<name>`` (ids as the keys take)."""
    if role in FIXED_ROLES:
        return role
    for prefix in (ROBOT_PREFIX, SCRIPT_PREFIX):
        if role.startswith(prefix):
            try:
                check_robot_id(role[len(prefix) :])
            except ValueError as exc:
                raise CertError(f"role {role!r}: {exc}") from None
            return role
    raise CertError(
        f"role {role!r}: use router, console, monitor, {ROBOT_PREFIX}<id> or {SCRIPT_PREFIX}<name>"
    )


def role_files(directory: Path, role: str) -> RoleFiles:
    """``ca.pem``, ``<role>.pem`` and ``<role>.key`` in ``directory``; a CertError naming what is missing."""
    check_role(role)
    files = RoleFiles(role, directory / "ca.pem", directory / f"{role}.pem", directory / f"{role}.key")
    missing = [p.name for p in (files.ca, files.cert, files.key) if not p.is_file()]
    if missing:
        raise CertError(
            f"--certs {directory}: no {', '.join(missing)} (make them with `pneuma certs --out "
            f"{directory} ...` naming role {role})"
        )
    return RoleFiles(role, files.ca.resolve(), files.cert.resolve(), files.key.resolve())


def roles_in(directory: Path) -> list[str]:
    """Every role with a certificate in ``directory`` (from the file names ``<role>.pem``), sorted."""
    out = []
    for p in sorted(directory.glob("*.pem")):
        if p.stem == "ca":
            continue
        try:
            out.append(check_role(p.stem))
        except CertError:
            continue  # another file: not one of ours
    return out


def host_names(extra: Iterable[str] = ()) -> list[str]:
    """What the router's certificate names: loopback, this machine's name, and ``extra``."""
    names = ["localhost", "127.0.0.1", "::1", socket.gethostname()]
    return names + [n for n in extra if n not in names]


def make(directory: Path, roles: Iterable[str], hosts: Iterable[str] = ()) -> list[Path]:
    """The CA (made unless ``directory`` has one, whose key then signs) and each role's certificate
    not there yet; returns the files written."""
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization

    roles = [check_role(r) for r in roles]
    directory.mkdir(parents=True, exist_ok=True, mode=0o700)
    ca_cert_path, ca_key_path = directory / "ca.pem", directory / "ca.key"
    written: list[Path] = []
    if ca_cert_path.is_file() != ca_key_path.is_file():
        raise CertError(f"{directory}: ca.pem and ca.key go together; one is missing (start a new directory)")
    if ca_cert_path.is_file():
        ca_cert = x509.load_pem_x509_certificate(ca_cert_path.read_bytes())
        ca_key = serialization.load_pem_private_key(ca_key_path.read_bytes(), password=None)
    else:
        ca_key, ca_cert = _issue("pneuma ca", None, None, CA_DAYS, hosts=None)
        written += _write(directory / "ca", ca_key, ca_cert)
    for role in roles:
        if (directory / f"{role}.pem").is_file():
            continue
        key, cert = _issue(role, ca_key, ca_cert, ROLE_DAYS, hosts=host_names(hosts))
        written += _write(directory / role, key, cert)
    return written


def common_name(cert_path: Path) -> str:
    """The certificate's common name (its role)."""
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    return str(cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value)


# ----------------------------------------------------------------------------------- issuing
def _issue(cn: str, ca_key: Any, ca_cert: Any, days: int, hosts: list[str] | None) -> tuple[Any, Any]:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])
    now = dt.datetime.now(dt.UTC)
    is_ca = ca_key is None
    b = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject if is_ca else ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=is_ca, path_length=0 if is_ca else None), critical=True)
    )
    if is_ca:
        usage = {"key_cert_sign": True, "crl_sign": True, "digital_signature": False}
    else:
        usage = {"key_cert_sign": False, "crl_sign": False, "digital_signature": True}
        eku = [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
        b = b.add_extension(x509.ExtendedKeyUsage(eku), critical=False)
        alt: list[x509.GeneralName] = [x509.DNSName(cn)]
        for n in hosts or []:
            try:
                alt.append(x509.IPAddress(ipaddress.ip_address(n)))
            except ValueError:
                alt.append(x509.DNSName(n))
        b = b.add_extension(x509.SubjectAlternativeName(alt), critical=False)
    b = b.add_extension(
        x509.KeyUsage(
            content_commitment=False,
            key_encipherment=False,
            data_encipherment=False,
            key_agreement=False,
            encipher_only=False,
            decipher_only=False,
            **usage,
        ),
        critical=True,
    )
    cert = b.sign(key if is_ca else ca_key, hashes.SHA256())
    return key, cert


def _write(stem: Path, key: Any, cert: Any) -> list[Path]:
    key_path, cert_path = stem.with_suffix(".key"), stem.with_suffix(".pem")
    write_pem(key, cert, key_path, cert_path)
    return [cert_path, key_path]


def write_pem(key: Any, cert: Any, key_path: Path, cert_path: Path) -> None:
    """A private key (PKCS#8 PEM, created 0600 and moved into place whole) and its certificate (PEM)."""
    from cryptography.hazmat.primitives import serialization

    pem_key = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    tmp = key_path.with_suffix(".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(pem_key)
    os.replace(tmp, key_path)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.PEM))
