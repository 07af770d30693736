"""Secrets: API tokens, password hashes and the login rate limit.

API tokens are 32 random bytes from :mod:`secrets` (256 bits), shown once and stored only as
their SHA-256. A slow, salted hash (argon2, bcrypt) exists to make guessing a *low-entropy*
secret from its hash expensive; a uniformly random 256-bit token cannot be guessed whatever
the hash costs (2^255 tries on average), and SHA-256 is preimage-resistant, so a leaked table
reveals no usable token. A fast hash also lets each request look its token up by an index
(no per-user salt to try). Passwords are chosen by people and have low entropy: they get
argon2id (``argon2-cffi``'s defaults: RFC 9106 low-memory profile) with a per-password salt.

Nothing in this module logs or formats a secret into a message.
"""

from __future__ import annotations

import hashlib
import secrets
import threading
import time
from collections import deque

__all__ = [
    "new_token", "token_hash", "hash_password", "verify_password", "RateLimiter",
    "TOKEN_PREFIX",
]

TOKEN_PREFIX = "sho_"
"""Every API token starts with this, so a leaked one is recognisable in a scan."""


def new_token() -> str:
    """A new API token: ``sho_`` and 43 URL-safe characters (32 random bytes)."""
    return TOKEN_PREFIX + secrets.token_urlsafe(32)


def token_hash(token: str) -> str:
    """Hex SHA-256 of a token (what the database stores and looks up)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def _hasher():  # lazily: argon2 is in the service extra
    from argon2 import PasswordHasher

    return PasswordHasher()


def hash_password(password: str) -> str:
    """An argon2id hash of ``password`` (salted; the parameters are in the string)."""
    if not password:
        raise ValueError("the password is empty")
    return _hasher().hash(password)


def verify_password(password_hash: str | None, password: str) -> bool:
    """Whether ``password`` matches ``password_hash`` (``False`` for a user without one)."""
    from argon2.exceptions import InvalidHashError, VerificationError

    if not password_hash:
        return False
    try:
        return bool(_hasher().verify(password_hash, password))
    except (VerificationError, InvalidHashError):
        return False


class RateLimiter:
    """At most ``limit`` events per key in any ``window`` seconds (a sliding log, in memory).

    The service counts failed logins per ``(user name, client address)``: the sixth failure in
    a minute and every try after it until the oldest failure is a minute old get 429. In memory
    is enough for one server process; behind several workers put it in front (a proxy).
    """

    def __init__(self, limit: int, window: float = 60.0, clock=time.monotonic,
                 max_keys: int = 10_000) -> None:
        self.limit = limit
        self.window = window
        self.clock = clock
        self.max_keys = max_keys
        self._events: dict[object, deque[float]] = {}
        self._lock = threading.Lock()

    def _trim(self, key: object, now: float) -> deque[float]:
        q = self._events.get(key, deque())
        while q and now - q[0] >= self.window:
            q.popleft()
        if not q:
            self._events.pop(key, None)
        return q

    def blocked(self, key: object) -> float:
        """Seconds until ``key`` may try again (0 if it may now)."""
        with self._lock:
            now = self.clock()
            q = self._trim(key, now)
            if len(q) < self.limit:
                return 0.0
            return max(self.window - (now - q[0]), 0.001)

    def hit(self, key: object) -> None:
        """Record one event (a failed login) for ``key``."""
        with self._lock:
            now = self.clock()
            if len(self._events) >= self.max_keys:  # forget keys whose window has passed
                for k in list(self._events):
                    self._trim(k, now)
            q = self._trim(key, now)
            q.append(now)
            self._events[key] = q

    def reset(self, key: object) -> None:
        """Forget ``key`` (after a successful login)."""
        with self._lock:
            self._events.pop(key, None)
