"""File formats (one module per format). The core never imports this package."""

from .dca1000 import DCA1000_DEVICES, DCA1000Capture, open_dca1000, read_dca1000, write_dca1000
from .hdf5 import load_hdf5, save_hdf5
from .layout import load_layout
from .npz import load_npz, save_npz
from .results import (
    RESULTS_SCHEMA_VERSION,
    objects_csv,
    read_results_json,
    results_json,
    write_objects_csv,
    write_results_json,
)
from .scenario import (
    SCENARIO_SCHEMA,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
    simulate_scenario,
)
from .schemas import SCHEMAS, json_schema, schema_path
from .ti_config import TIConfig, read_ti_config
from .touchstone import read_touchstone, write_touchstone

__all__ = [
    "RESULTS_SCHEMA_VERSION",
    "write_results_json",
    "write_objects_csv",
    "results_json",
    "read_results_json",
    "objects_csv",
    "SCENARIO_SCHEMA",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "simulate_scenario",
    "read_touchstone",
    "write_touchstone",
    "save_npz",
    "load_npz",
    "save_hdf5",
    "load_hdf5",
    "DCA1000_DEVICES",
    "DCA1000Capture",
    "open_dca1000",
    "read_dca1000",
    "write_dca1000",
    "TIConfig",
    "read_ti_config",
    "load_layout",
    "SCHEMAS",
    "json_schema",
    "schema_path",
]
