"""Exception types of asecli.

The engine's ``InvalidInput`` (bad parameter, file or key; a ``ValueError``) and
``NumericalError`` (a valid computation that failed; a ``RuntimeError``) are
re-exported here so that callers catch one module's types.
"""
from ._core import InvalidInput, NumericalError

__all__ = ["InvalidInput", "NumericalError", "AsecliWarning", "one_line"]


def one_line(e) -> str:
    """The message of exception ``e`` on one line (the command line's error line, a
    failed campaign sample's message)."""
    # Library messages may list several problems on indented "- " bullet lines; only the
    # bullet goes, so an option name such as "--jobs" keeps its dashes.
    parts = (part.strip() for part in str(e).splitlines())
    return "; ".join(p[2:].lstrip() if p.startswith("- ") else p for p in parts if p)


class AsecliWarning(UserWarning):
    """A result computed outside the validity range of its theory or inputs.

    Emitted with :func:`warnings.warn`; ``code`` is a short kebab-case id (see
    docs/user-guide.md, JSON contract) and ``message`` the sentence a user reads. The
    command line prints each once on stderr, lists them under ``"warnings"`` in every JSON
    result and, with ``--strict``, exits 2 on the first.
    """

    def __init__(self, code: str, message: str):
        super().__init__(f"{message} [{code}]")
        self.code = code
        self.message = message

    def to_dict(self) -> dict:
        return {"code": self.code, "message": self.message}
