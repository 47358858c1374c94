"""Exception types of asecli.

The engine's ``InvalidInput`` (bad parameter, file or key; a ``ValueError``) and
``NumericalError`` (a valid computation that failed; a ``RuntimeError``) are
re-exported here so that callers catch one module's types.
"""
from ._core import InvalidInput, NumericalError

__all__ = ["InvalidInput", "NumericalError", "AsecliWarning"]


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
