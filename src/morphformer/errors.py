"""User-facing error types. The CLI prints `error: <message>` and exits with status 2."""


class MorphformerError(Exception):
    """Base class of every error caused by user input (a file, a flag, a request)."""


class EmbodimentError(MorphformerError):
    """A robot description or action-joint selection that cannot become an Embodiment."""


class ConfigError(MorphformerError):
    """An unknown preset, an invalid option value, or a config that does not match a checkpoint."""


class CheckpointError(MorphformerError):
    """A missing, corrupt or incompatible checkpoint."""


class DatasetMismatchError(MorphformerError):
    """A dataset whose features do not match the embodiment or preset it is bound to."""


class SimError(MorphformerError):
    """An unknown embodiment/task pair, a missing expert, or an unusable output location."""


class TrainingDivergedError(MorphformerError):
    """A non-finite loss or batch during training."""


class TrainingStopped(MorphformerError):
    """SIGINT or SIGTERM during training: the run saved a checkpoint at the step it had reached."""

    def __init__(self, message: str, signal_number: int):
        super().__init__(message)
        self.signal_number = signal_number

    def __reduce__(self):  # so a training worker process can hand it back to its parent
        return type(self), (str(self), self.signal_number)


class Terminated(KeyboardInterrupt):
    """SIGTERM outside training (`morphformer` installs the handler that raises it): raised where the
    process is, so it unwinds like Ctrl-C, its cleanup running, instead of dying on Python's default."""


class RequestError(MorphformerError):
    """A policy-server request that is not a valid observation (keys, shapes, dtypes, size)."""


class TooManyJointsError(ConfigError, ValueError):
    """A robot with more action joints than the model has action dims (a ValueError too, as before)."""


class StudyError(ConfigError):
    """An unknown study, a study run that its budget or its earlier results forbid, or a corrupt results file."""
