"""Design studies: YAML study files, their validation, runs, reports and batches."""

from .errors import StudyError
from .loader import load_study, read_yaml, validate_study
from .resolve import Design, ResolvedStudy, resolve_study

__all__ = ["StudyError", "load_study", "read_yaml", "validate_study", "Design", "ResolvedStudy", "resolve_study"]
