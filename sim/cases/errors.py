"""Errors that the command line reports as one line and exit code 2."""


import re

SHOWN_PATH = 200  # characters of a path a message shows (a longer one is cut in the middle)
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def shown_path(path: str) -> str:
    """``path`` as a message shows it: control characters (a NUL byte, a line break) escaped, at most
    ``SHOWN_PATH`` characters (the middle cut out), so that the message stays one readable line."""
    text = _CONTROL.sub(lambda m: repr(m.group())[1:-1], path)
    if len(text) > SHOWN_PATH:
        half = SHOWN_PATH // 2 - 2
        text = f"{text[:half]}...{text[-half:]}"
    return text


class CaseError(ValueError):
    """A case file is malformed: names the file, the field and the value."""

    def __init__(self, path, field, message):
        # one line whatever the parts hold (a parser's message or a quoted value may carry a newline)
        self.path, self.field, self.message = str(path), field, " ".join(str(message).splitlines())
        super().__init__(f"{shown_path(self.path)}: {self.field}: {self.message}")

    def __reduce__(self):  # picklable, so that an error in a worker process reaches the command line
        return (CaseError, (self.path, self.field, self.message))
