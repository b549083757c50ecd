"""Errors that the command line reports as one line and exit code 2."""


class CaseError(ValueError):
    """A case file is malformed: names the file, the field and the value."""

    def __init__(self, path, field, message):
        self.path, self.field = str(path), field
        super().__init__(f"{path}: {field}: {message}")
