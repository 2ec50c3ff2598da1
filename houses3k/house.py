"""Deprecated: the builders moved to :mod:`houses3k.builder` (beside :mod:`houses3k.model.house`,
the House record, this module's name read as the record's). Import ``houses3k.build_house`` or
``houses3k.builder``; this alias goes in the next minor release."""
import warnings

from houses3k.builder import *  # noqa: F403

warnings.warn("houses3k.house is deprecated: import houses3k.builder (or houses3k.build_house)", DeprecationWarning,
              stacklevel=2)
