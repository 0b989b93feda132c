"""A secure colony's TLS: a per-colony CA and the certificates it signs, beside the credentials.

``<out>/secrets/`` (mode 0700, every file 0600, written atomically) gets, with ``--tls``:

``ca.crt`` / ``ca.key``          the colony's CA (ECDSA P-256, 10 years); ``ca.key`` signs the rest and
                                 never leaves the world host
``router.crt`` / ``router.key``  the embedded router's certificate: SubjectAltName 127.0.0.1,
                                 localhost and every host it is told it is reached by (``--listen``,
                                 ``pega secrets --host``); server authentication only
``<user>.crt`` / ``<user>.key``  each user's client certificate (common name = the user), for mutual
                                 TLS: a client without one signed by the colony's CA cannot connect

A file that is there and still valid (signed by this CA, matching its key, more than a day from
expiry, the router's naming every host asked for) is kept, so copies on other hosts stay valid;
others are issued again. A CA that is there but unreadable is an error (a new CA would silently
lock out every host holding the old one): delete ``ca.crt`` and ``ca.key`` to make a new one.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
from collections.abc import Iterable
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from pega.schemas.atomic import write_bytes_atomic
from pega.schemas.config import ConfigError
from pega.services.bus import TLS_CA, TlsFiles, endpoint_host

ROUTER = "router"
CA_KEY = "ca.key"
LOOPBACK = ("127.0.0.1", "localhost")
_CA_DAYS, _LEAF_DAYS = 3650, 825
_MARGIN = dt.timedelta(days=1)


def _name(common_name: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, "pega colony"),
                      x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def _general_name(host: str) -> x509.GeneralName:
    try:
        return x509.IPAddress(ipaddress.ip_address(host))
    except ValueError:
        return x509.DNSName(host)


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    write_bytes_atomic(path, key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()), private=True)


def _write_cert(path: Path, cert: x509.Certificate) -> None:
    write_bytes_atomic(path, cert.public_bytes(serialization.Encoding.PEM), private=True)


def _load(cert_path: Path, key_path: Path | None):
    """(certificate, private key or None) of two PEM files; None if either is missing or malformed."""
    try:
        cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
        key = serialization.load_pem_private_key(key_path.read_bytes(), None) if key_path else None
    except (OSError, ValueError, TypeError):
        return None
    if key is not None and key.public_key().public_bytes(
            serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo) != cert.public_key(
            ).public_bytes(serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo):
        return None
    return cert, key


def _builder(subject: x509.Name, issuer: x509.Name, public_key, days: int) -> x509.CertificateBuilder:
    now = dt.datetime.now(dt.timezone.utc)
    return (x509.CertificateBuilder().subject_name(subject).issuer_name(issuer).public_key(public_key)
            .serial_number(x509.random_serial_number()).not_valid_before(now - dt.timedelta(minutes=5))
            .not_valid_after(now + dt.timedelta(days=days))
            .add_extension(x509.SubjectKeyIdentifier.from_public_key(public_key), critical=False))


def _new_ca(d: Path):
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (_builder(_name(f"pega colony CA {d.parent.name}"), _name(f"pega colony CA {d.parent.name}"),
                     key.public_key(), _CA_DAYS)
            .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=False, content_commitment=False, key_encipherment=False,
                                         data_encipherment=False, key_agreement=False, key_cert_sign=True,
                                         crl_sign=True, encipher_only=False, decipher_only=False), critical=True)
            .sign(key, hashes.SHA256()))
    _write_key(d / CA_KEY, key)
    _write_cert(d / TLS_CA, cert)
    return cert, key


def _issue(d: Path, ca, who: str, hosts: list[str] | None) -> None:
    """A certificate for ``who`` signed by ``ca`` (server with ``hosts``, else client)."""
    ca_cert, ca_key = ca
    key = ec.generate_private_key(ec.SECP256R1())
    usage = ExtendedKeyUsageOID.SERVER_AUTH if hosts is not None else ExtendedKeyUsageOID.CLIENT_AUTH
    cert = (_builder(_name(who), ca_cert.subject, key.public_key(), _LEAF_DAYS)
            .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.KeyUsage(digital_signature=True, content_commitment=False, key_encipherment=False,
                                         data_encipherment=False, key_agreement=False, key_cert_sign=False,
                                         crl_sign=False, encipher_only=False, decipher_only=False), critical=True)
            .add_extension(x509.ExtendedKeyUsage([usage]), critical=False)
            .add_extension(x509.SubjectAlternativeName([_general_name(h) for h in (hosts or [who])]), critical=False)
            .sign(ca_key, hashes.SHA256()))
    _write_key(d / f"{who}.key", key)
    _write_cert(d / f"{who}.crt", cert)


def _names(cert: x509.Certificate) -> set[str]:
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return set()
    return {str(n.value) for n in san}


def _valid(d: Path, ca_cert: x509.Certificate, who: str, hosts: Iterable[str] = ()) -> bool:
    got = _load(d / f"{who}.crt", d / f"{who}.key")
    if got is None:
        return False
    cert = got[0]
    try:
        cert.verify_directly_issued_by(ca_cert)
    except (ValueError, TypeError, Exception):  # InvalidSignature is not a ValueError
        return False
    return cert.not_valid_after_utc - _MARGIN > dt.datetime.now(dt.timezone.utc) and set(hosts) <= _names(cert)


def router_hosts(endpoints: Iterable[str | None]) -> list[str]:
    """The hosts the router's certificate must name: loopback and each endpoint's host (not a wildcard)."""
    hosts = list(LOOPBACK)
    for ep in endpoints:
        host = endpoint_host(ep) if ep else None
        if host and host not in hosts and host not in ("0.0.0.0", "::", "[::]"):
            hosts.append(host.strip("[]"))
    return hosts


def ensure_tls(d: Path, users: list[str], hosts: Iterable[str] = LOOPBACK) -> TlsFiles:
    """The CA, the router's certificate (naming ``hosts``) and one client certificate per user in
    ``d`` (the secrets directory), made where missing or no longer valid (see the module). Returns
    the router's files. ConfigError if the CA is there but unusable."""
    d = Path(d)
    hosts = list(dict.fromkeys([*LOOPBACK, *hosts]))
    ca_path, key_path = d / TLS_CA, d / CA_KEY
    ca = None
    if ca_path.exists() or key_path.exists():
        ca = _load(ca_path, key_path if key_path.exists() else None)
        if ca is None:
            raise ConfigError(f"the colony's CA in {d} ({TLS_CA}, {CA_KEY}) is unreadable or its key does not "
                              f"match; delete both to make a new CA (then copy the new files to every host)")
    wanted = [(ROUTER, hosts), *((u, ()) for u in users)]
    if ca is not None and all(_valid(d, ca[0], who, h) for who, h in wanted):
        return router_files(d)
    if ca is None:
        ca = _new_ca(d)
    elif ca[1] is None:
        raise ConfigError(f"certificates in {d} must be issued but the CA's key {key_path} is missing")
    for who, h in wanted:
        if who == ROUTER and (got := _load(d / f"{ROUTER}.crt", None)) is not None:
            h = list(dict.fromkeys([*h, *sorted(_names(got[0]) - set(h))]))  # keep the names it had
        if not _valid(d, ca[0], who, h):
            _issue(d, ca, who, list(h) if who == ROUTER else None)
    for stale in d.glob("robot-*.crt"):
        if stale.stem not in users:
            stale.unlink()
            (d / f"{stale.stem}.key").unlink(missing_ok=True)
    return router_files(d)


def router_files(d: Path) -> TlsFiles:
    return TlsFiles(Path(d) / TLS_CA, Path(d) / f"{ROUTER}.crt", Path(d) / f"{ROUTER}.key")
