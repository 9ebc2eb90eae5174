"""HTTPS for the console: the certificate and key uvicorn serves with (``pneuma server --tls``).

Either the operator's own (``--cert FILE --key FILE``) or a self-signed one made under
``PNEUMA_HOME/tls`` (the key 0600), made again when it is missing, expires within a day or does not
name the address asked for. A self-signed certificate encrypts the link but proves nothing to a
browser that has not been told to trust it (it warns once); scripts pass it as their CA file.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import socket
import ssl
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pneuma.robot.errors import ParameterError

SELF_SIGNED_DAYS = 365
"""A year: long enough not to expire under a running bench, short enough to be renewed by a restart."""
RENEW_BEFORE = dt.timedelta(days=1)


@dataclass(frozen=True)
class TlsFiles:
    cert: Path
    key: Path
    self_signed: bool = False


def from_files(cert: Path | None, key: Path | None) -> TlsFiles:
    """``--cert`` and ``--key``: both or neither, each a readable file."""
    if (cert is None) != (key is None):
        raise ParameterError("--cert and --key go together: give both (or neither, for a self-signed one)")
    assert cert is not None and key is not None
    for flag, path in (("--cert", cert), ("--key", key)):
        if not path.is_file():
            raise ParameterError(f"{flag} {path}: no such file")
    return TlsFiles(cert.resolve(), key.resolve())


def names_for(host: str) -> list[str]:
    """What a certificate for a console on ``host`` names: loopback, this machine, and ``host``."""
    names = ["localhost", "127.0.0.1", "::1", socket.gethostname()]
    if host not in ("", "0.0.0.0", "::") and host not in names:
        names.append(host)
    return names


def self_signed(home: Path, host: str = "127.0.0.1") -> TlsFiles:
    """The console's self-signed certificate under ``home/tls``, made (again) when needed."""
    from cryptography import x509

    d = home / "tls"
    cert_path, key_path = d / "console.crt", d / "console.key"
    names = names_for(host)
    if cert_path.is_file() and key_path.is_file():
        try:
            cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
            san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
            have = {str(n) for n in san.get_values_for_type(x509.DNSName)}
            have |= {str(n) for n in san.get_values_for_type(x509.IPAddress)}
            fresh = cert.not_valid_after_utc - dt.datetime.now(dt.UTC) > RENEW_BEFORE
            if fresh and {str(_ip_or_name(n)) for n in names} <= have:
                return TlsFiles(cert_path, key_path, self_signed=True)
        except (ValueError, x509.ExtensionNotFound):
            pass  # unreadable or not ours: made again below
    _make(cert_path, key_path, names)
    return TlsFiles(cert_path, key_path, self_signed=True)


def _ip_or_name(name: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address | str:
    try:
        return ipaddress.ip_address(name)
    except ValueError:
        return name


def _make(cert_path: Path, key_path: Path, names: list[str]) -> None:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID
    from pneuma.robot.node.certs import write_pem

    cert_path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    key = ec.generate_private_key(ec.SECP256R1())
    subject = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"pneuma console {names[3]}")])
    alt: list[x509.GeneralName] = []
    for n in names:
        v = _ip_or_name(n)
        alt.append(x509.DNSName(v) if isinstance(v, str) else x509.IPAddress(v))
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(subject)
        .issuer_name(subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=SELF_SIGNED_DAYS))
        .add_extension(x509.SubjectAlternativeName(alt), critical=False)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .sign(key, hashes.SHA256())
    )
    write_pem(key, cert, key_path, cert_path)


# ------------------------------------------------------------------------------ command line
def from_args(args: Any, host: str) -> TlsFiles | None:
    """What ``--tls``, ``--cert`` and ``--key`` ask for: None (plain HTTP), the given files, or the
    self-signed certificate under PNEUMA_HOME."""
    if not args.tls:
        if args.cert is not None or args.key is not None:
            raise ParameterError("--cert and --key are for --tls: add --tls (or leave them out)")
        return None
    if args.cert is not None or args.key is not None:
        return from_files(args.cert, args.key)
    from pneuma.server.home import pneuma_home

    return self_signed(pneuma_home(), host)


def client_context(tls: TlsFiles) -> ssl.SSLContext:
    """An SSL context for the console's own clients (``pneuma up`` waiting for its console) that
    trusts ``tls``'s certificate; a self-signed one is checked against the names it carries."""
    ctx = ssl.create_default_context(cafile=str(tls.cert))
    ctx.verify_flags |= ssl.VERIFY_X509_PARTIAL_CHAIN  # an operator's leaf certificate as the anchor
    ctx.check_hostname = tls.self_signed
    return ctx
