"""Errors that the command line reports as one line and exit code 2."""


class CaseError(ValueError):
    """A case file is malformed: names the file, the field and the value."""

    def __init__(self, path, field, message):
        # one line whatever the parts hold (a parser's message or a quoted value may carry a newline)
        self.path, self.field, self.message = str(path), field, " ".join(str(message).splitlines())
        super().__init__(f"{self.path}: {self.field}: {self.message}")

    def __reduce__(self):  # picklable, so that an error in a worker process reaches the command line
        return (CaseError, (self.path, self.field, self.message))
