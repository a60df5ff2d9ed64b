"""Security of a served line: certificates, Basic256Sha256, user and password.

On loopback (the default) the server offers the ``None`` security policy and anonymous
sessions: only programs on this machine can reach it. Bound to another address (``--host``),
it offers only ``Basic256Sha256`` with ``SignAndEncrypt``, with the server's certificate and
key (given, or generated self-signed once into a PKI directory), refuses anonymous sessions
and accepts one user whose password comes from the environment (never the command line,
which other users of the machine can read). With a trust directory, only client certificates
found there are accepted; without one every client certificate is accepted for encryption
and the password authenticates the user.
"""

from __future__ import annotations

import hmac
import os
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from webtension.errors import ParameterError
from webtension.opcua._asyncua import ua_module

__all__ = ["PASSWORD_ENV", "SecurityOptions", "apply_security", "apply_loopback",
           "NoAdminRuleset"]

#: Environment variable holding the password of ``--user``.
PASSWORD_ENV = "WEBTENSION_OPCUA_PASSWORD"

#: Application URI of the server (it is also in its certificate).
APPLICATION_URI = "urn:webtension:opcua:server"


@dataclass(frozen=True)
class SecurityOptions:
    """Security settings of a server bound off loopback.

    Parameters
    ----------
    user : str
        The one user name accepted.
    password : str
        Its password.
    certificate, private_key : Path or None
        The server's certificate (DER or PEM) and private key (PEM); None: generate a
        self-signed pair in ``pki_dir`` the first time.
    pki_dir : Path
        Where generated certificates live (``server_cert.der``, ``server_key.pem``).
    trust_dir : Path or None
        Directory of trusted client certificates (None: accept any client certificate).
    """

    user: str
    password: str
    certificate: Path | None = None
    private_key: Path | None = None
    pki_dir: Path = Path.home() / ".config" / "webtension" / "opcua"
    trust_dir: Path | None = None

    def __post_init__(self) -> None:
        if not self.user:
            raise ParameterError("--user", self.user, "a user name (needed with --host)")
        if len(self.password) < 8:
            raise ParameterError(PASSWORD_ENV, "***", "a password of at least 8 characters "
                                 "in the environment variable")
        if (self.certificate is None) != (self.private_key is None):
            raise ParameterError("--cert/--key", (self.certificate, self.private_key),
                                 "both or neither")
        for name, path in (("--cert", self.certificate), ("--key", self.private_key)):
            if path is not None and not path.is_file():
                raise ParameterError(name, str(path), "an existing file")
        if self.trust_dir is not None and not self.trust_dir.is_dir():
            raise ParameterError("--trust", str(self.trust_dir), "an existing directory")

    @classmethod
    def from_environment(cls, user: str | None, **paths: Any) -> SecurityOptions:
        """Options with the password read from :data:`PASSWORD_ENV`.

        Parameters
        ----------
        user : str or None
            The user name (required).
        **paths : Path
            ``certificate``, ``private_key``, ``pki_dir``, ``trust_dir``.
        """
        if not user:
            raise ParameterError("--user", user, f"a user name when --host is given (its "
                                 f"password in the environment variable {PASSWORD_ENV})")
        password = os.environ.get(PASSWORD_ENV, "")
        return cls(user=user, password=password,
                   **{k: v for k, v in paths.items() if v is not None})


class NoAdminRuleset:
    """asyncua permission ruleset: sessions read, write, browse, subscribe and call methods;
    nobody manages nodes.

    asyncua's own ruleset lets an ``Admin`` role add and delete nodes and references; this one
    has no such role at all, so AddNodes, DeleteNodes, AddReferences, DeleteReferences and
    RegisterServer are refused (``BadUserAccessDenied``) whoever asks. Anonymous sessions
    get the same rights as a user where the server admits them (loopback); off loopback the
    user manager admits no anonymous session in the first place.
    """

    def __init__(self) -> None:
        ua = ua_module()
        from asyncua.crypto.permission_rules import USER_TYPES, UserRole

        self._allowed = {ua.NodeId(t) for t in USER_TYPES}
        self._roles = {UserRole.User, UserRole.Anonymous}

    def check_validity(self, user: Any, action_type_id: Any, body: Any) -> bool:
        """Whether ``user`` may send a request of type ``action_type_id``.

        Parameters
        ----------
        user : asyncua User
            The session's user.
        action_type_id : asyncua NodeId
            The request's binary encoding id.
        body : bytes
            The request (unused).
        """
        return user is not None and user.role in self._roles and action_type_id in self._allowed


class _AnonymousOnlyManager:
    """asyncua user manager of the loopback server: anonymous sessions only, never an admin."""

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> Any:
        from asyncua.crypto.permission_rules import User, UserRole

        # ``certificate`` is the secure channel's client certificate (a client may send one
        # even over the None policy), not a user identity: only a user name is refused here.
        if username is not None or password is not None:
            return None
        return User(role=UserRole.User, name="anonymous")


class _OneUserManager:
    """asyncua user manager: one user and password, compared in constant time."""

    def __init__(self, user: str, password: str) -> None:
        self._user = user.encode()
        self._password = password.encode()

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> Any:
        from asyncua.crypto.permission_rules import User, UserRole

        if username is None or password is None:
            return None
        ok_user = hmac.compare_digest(username.encode(), self._user)
        ok_password = hmac.compare_digest(password.encode(), self._password)
        return User(role=UserRole.User, name=username) if ok_user and ok_password else None


def user_manager(options: SecurityOptions | None) -> Any:
    """The asyncua user manager of ``options`` (pass it to ``asyncua.Server``).

    Parameters
    ----------
    options : SecurityOptions or None
        The security settings (None: the loopback server, anonymous sessions only).
    """
    if options is None:
        return _AnonymousOnlyManager()
    return _OneUserManager(options.user, options.password)


def apply_loopback(server: Any) -> None:
    """Restrict a loopback ``server`` to the None policy, anonymous sessions, no node management.

    No UserName token is offered: over the None policy a password would travel in plain
    text, and there is no user to log in as anyway.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server, not yet started, built with ``user_manager(None)``.
    """
    ua = ua_module()

    server.set_security_policy([ua.SecurityPolicyType.NoSecurity],
                               permission_ruleset=NoAdminRuleset())
    server.set_identity_tokens([ua.AnonymousIdentityToken])
    server.allow_remote_admin(False)


async def apply_security(server: Any, options: SecurityOptions) -> None:
    """Restrict ``server`` to Basic256Sha256 SignAndEncrypt with certificates and a user.

    Parameters
    ----------
    server : asyncua.Server
        An initialised server, not yet started, built with :func:`user_manager`.
    options : SecurityOptions
        Certificates, user, trust.
    """
    ua = ua_module()
    from cryptography.x509.oid import ExtendedKeyUsageOID

    cert, key = options.certificate, options.private_key
    if cert is None or key is None:
        from asyncua.crypto.cert_gen import setup_self_signed_certificate

        options.pki_dir.mkdir(parents=True, exist_ok=True)
        cert = options.pki_dir / "server_cert.der"
        key = options.pki_dir / "server_key.pem"
        await setup_self_signed_certificate(
            key, cert, APPLICATION_URI, socket.gethostname(),
            [ExtendedKeyUsageOID.CLIENT_AUTH, ExtendedKeyUsageOID.SERVER_AUTH],
            {"countryName": "XX", "organizationName": "webtension", "commonName": "webtension"})
        os.chmod(key, 0o600)
    await server.load_certificate(str(cert))
    await server.load_private_key(str(key))
    server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt],
                               permission_ruleset=NoAdminRuleset())
    server.set_identity_tokens([ua.UserNameIdentityToken])
    server.allow_remote_admin(False)
    if options.trust_dir is not None:
        server.set_certificate_validator(_TrustDirectory(options.trust_dir))


class _TrustDirectory:
    """Certificate validator of ``--trust DIR``, reloaded when the directory changes.

    An empty directory trusts nobody (asyncua's TrustStore cannot be built from no
    certificate, so this answers ``BadCertificateUntrusted`` itself); a certificate copied into
    the directory while the server runs is trusted from the next connection on.
    """

    def __init__(self, folder: Path) -> None:
        self._folder = folder
        self._seen: tuple[tuple[str, float], ...] | None = None
        self._validator: Any = None

    async def __call__(self, cert: Any, app_description: Any) -> None:
        ua = ua_module()
        from asyncua.common.utils import ServiceError
        from asyncua.crypto.truststore import TrustStore
        from asyncua.crypto.validator import CertificateValidator, CertificateValidatorOptions

        listing = tuple(sorted((p.name, p.stat().st_mtime) for p in self._folder.iterdir()
                               if p.is_file() and p.suffix.lower() in (".der", ".pem")))
        if listing != self._seen:
            self._seen, self._validator = listing, None
            if listing:
                store: TrustStore | None = TrustStore([self._folder], [])
                try:
                    await store.load()  # type: ignore[union-attr]
                except ValueError:  # no certificate could be read from the files
                    store = None
                if store is not None:
                    self._validator = CertificateValidator(
                        CertificateValidatorOptions.TRUSTED_VALIDATION
                        | CertificateValidatorOptions.PEER_CLIENT, store)
        if self._validator is None:
            raise ServiceError(ua.StatusCodes.BadCertificateUntrusted)
        await self._validator(cert, app_description)
