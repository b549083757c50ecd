"""Errors that the command line reports as one line and exit code 2."""


class CaseError(ValueError):
    """A case file is malformed: names the file, the field and the value."""

    def __init__(self, path, field, message):
        self.path, self.field, self.message = str(path), field, message
        super().__init__(f"{path}: {field}: {message}")

    def __reduce__(self):  # picklable, so that an error in a worker process reaches the command line
        return (CaseError, (self.path, self.field, self.message))
