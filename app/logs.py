"""Keys never reach a log: the access log's ``key=…`` (a sign-in link's query, a key sent
by mistake in a URL) is rewritten to ``key=[redacted]`` before any handler sees it.

:func:`install` puts :class:`RedactKeys` on uvicorn's loggers. ``app.main`` calls it when it
is imported, which every way of serving the app does (``uvicorn app.main:app`` in the
Makefile, the image and compose, the tests' servers, each ``--workers`` process) after
uvicorn has configured its logging, so the filter stays on."""

from __future__ import annotations

import logging
import re

#: ``key=`` up to the next ``&``, space or quote (or the end), in a path, query or message
KEY_VALUE = re.compile(r"(?i)(key=)[^&\s\"']*")
REDACTED = r"\1[redacted]"
LOGGERS = ("uvicorn.access", "uvicorn.error")


def redact(text: str) -> str:
    """``text`` with every ``key=VALUE`` made ``key=[redacted]``."""
    return KEY_VALUE.sub(REDACTED, text)


class RedactKeys(logging.Filter):
    """Rewrites ``key=…`` in a record's message and string arguments (uvicorn's access
    formatter unpacks the arguments, so they stay a tuple of the same length)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = redact(record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(redact(a) if isinstance(a, str) else a for a in record.args)
        return True


def install() -> None:
    """Put one :class:`RedactKeys` on each of uvicorn's loggers (idempotent)."""
    for name in LOGGERS:
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactKeys) for f in logger.filters):
            logger.addFilter(RedactKeys())
