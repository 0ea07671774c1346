"""The one error type every bad input becomes: file, key path, what was expected."""

from __future__ import annotations


class ConfigError(Exception):
    """A spec file is malformed; the CLI prints it and exits with status 2. ``more`` holds
    the file's further problems as (key path, message): every one is listed, one per line."""

    def __init__(self, file: str, key_path: str, message: str, more: list[tuple[str, str]] | None = None) -> None:
        self.file = file
        self.key_path = key_path
        self.message = message
        self.more = list(more or [])
        lines = [self._line(file, key, msg) for key, msg in [(key_path, message), *self.more]]
        super().__init__("\n".join(lines))

    @property
    def problems(self) -> list[tuple[str, str]]:
        return [(self.key_path, self.message), *self.more]

    @staticmethod
    def _line(file: str, key: str, msg: str) -> str:
        return f"{file}: {key}: {msg}" if key else f"{file}: {msg}"
