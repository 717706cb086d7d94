"""File formats (one module per format). The core never imports this package."""

from .results import RESULTS_SCHEMA_VERSION, write_objects_csv, write_results_json

__all__ = ["RESULTS_SCHEMA_VERSION", "write_results_json", "write_objects_csv"]
