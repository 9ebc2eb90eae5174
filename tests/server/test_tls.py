"""HTTPS and WSS for the console: the self-signed certificate under PNEUMA_HOME, --cert/--key, and
``pneuma server --tls`` / ``pneuma up --tls`` as real processes (https URLs, Secure cookies, WSS)."""

from __future__ import annotations

import http.cookiejar
import json
import os
import ssl
import stat
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
from conftest import Proc, free_port
from cryptography import x509
from pneuma.robot.errors import ParameterError
from pneuma.server import tls
from websockets.sync.client import connect

PNEUMA = [sys.executable, "-m", "pneuma.robot.cli.main"]


def env_for(home: Path) -> dict[str, str]:
    return dict(os.environ, PNEUMA_HOME=str(home), PYTHONUNBUFFERED="1")


def san(cert: Path) -> set[str]:
    c = x509.load_pem_x509_certificate(cert.read_bytes())
    names = c.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    return {str(n) for n in names.get_values_for_type(x509.DNSName)} | {
        str(n) for n in names.get_values_for_type(x509.IPAddress)
    }


# ------------------------------------------------------------------------------- certificates
def test_the_self_signed_certificate_is_made_once_with_a_private_key(tmp_path: Path) -> None:
    files = tls.self_signed(tmp_path)
    assert files.self_signed and files.cert == tmp_path / "tls" / "console.crt"
    assert stat.S_IMODE(files.key.stat().st_mode) == 0o600
    assert {"localhost", "127.0.0.1", "::1"} <= san(files.cert)
    first = files.cert.read_bytes()
    assert tls.self_signed(tmp_path).cert.read_bytes() == first, "kept while it is good"
    other = tls.self_signed(tmp_path, "10.1.2.3")
    assert "10.1.2.3" in san(other.cert) and other.cert.read_bytes() != first, "made again for a new name"


def test_cert_and_key_go_together_and_must_exist(tmp_path: Path) -> None:
    cert = tmp_path / "c.pem"
    cert.write_text("x")
    with pytest.raises(ParameterError, match="go together"):
        tls.from_files(cert, None)
    with pytest.raises(ParameterError, match=r"--key .*no such file"):
        tls.from_files(cert, tmp_path / "missing.pem")


def test_server_refuses_cert_without_tls(tmp_path: Path) -> None:
    out = subprocess.run(
        [*PNEUMA, "server", "--port", str(free_port()), "--cert", "a.pem", "--key", "b.pem"],
        capture_output=True,
        text=True,
        env=env_for(tmp_path),
        timeout=60,
    )
    assert out.returncode != 0
    assert "--cert and --key are for --tls" in out.stdout + out.stderr


# ------------------------------------------------------------------------------------ server
def test_pneuma_server_tls_serves_https_with_its_self_signed_certificate(tmp_path: Path) -> None:
    port = free_port()
    argv = [*PNEUMA, "server", "--tls", "--port", str(port), "--connect", f"tcp/127.0.0.1:{free_port()}"]
    server = Proc(argv, env_for(tmp_path))
    try:
        assert f"ready on https://127.0.0.1:{port}" in server.wait_for(": ready")
        cert = tmp_path / "tls" / "console.crt"
        ctx = ssl.create_default_context(cafile=str(cert))
        with urllib.request.urlopen(f"https://127.0.0.1:{port}/api/health", context=ctx, timeout=10) as r:
            assert r.status == 200 and json.loads(r.read())["ok"] is True
        with pytest.raises(urllib.error.URLError, match="CERTIFICATE_VERIFY_FAILED"):  # untold: untrusted
            urllib.request.urlopen(
                f"https://127.0.0.1:{port}/api/health", context=ssl.create_default_context(), timeout=10
            )
    finally:
        server.stop()


# ----------------------------------------------------------------------------------------- up
@pytest.fixture(scope="module")
def up_tls(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Proc, Path, dict[str, str]]]:
    home = tmp_path_factory.mktemp("pneuma-up-tls")
    argv = [
        *PNEUMA,
        "up",
        "--tls",
        "--port",
        str(free_port()),
        "--zenoh-listen",
        f"tcp/127.0.0.1:{free_port()}",
    ]
    up = Proc(argv, env_for(home))
    try:
        urls = {}
        for view in ("operator", "monitor"):
            urls[view] = up.wait_for(f"{view}: ", timeout=90).split(f"{view}: ", 1)[1].strip()
        yield up, home, urls
    finally:
        up.stop()


def test_up_tls_prints_https_urls_whose_pages_set_secure_cookies(
    up_tls: tuple[Proc, Path, dict[str, str]],
) -> None:
    _, home, urls = up_tls
    assert all(u.startswith("https://127.0.0.1:") for u in urls.values()), urls
    ctx = ssl.create_default_context(cafile=str(home / "tls" / "console.crt"))
    jar = http.cookiejar.CookieJar()
    opener = urllib.request.build_opener(
        urllib.request.HTTPSHandler(context=ctx), urllib.request.HTTPCookieProcessor(jar)
    )
    with opener.open(urls["operator"], timeout=15) as r:
        assert r.status == 200
        assert r.url == urls["operator"].split("?", 1)[0], "the token left the URL"
        assert b"viser" in r.read().lower()
    (cookie,) = list(jar)
    assert cookie.name == "pneuma_token" and cookie.secure and cookie.path == "/robots/arm1/operator"
    assert cookie.has_nonstandard_attr("HttpOnly")


def test_up_tls_streams_over_wss(up_tls: tuple[Proc, Path, dict[str, str]]) -> None:
    _, home, urls = up_tls
    ctx = ssl.create_default_context(cafile=str(home / "tls" / "console.crt"))
    base, query = urls["monitor"].split("?", 1)
    origin = base.split("/robots/", 1)[0]
    ws_url = origin.replace("https://", "wss://") + f"/api/robots/arm1/stream?{query}"
    with connect(ws_url, ssl=ctx, open_timeout=10, proxy=None, additional_headers={"Origin": origin}) as ws:
        assert json.loads(ws.recv(timeout=10))["id"] == "arm1"
