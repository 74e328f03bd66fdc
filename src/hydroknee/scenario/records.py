"""The scenario record: a :class:`~hydroknee.params.Config` plus output and validation
settings, a description and the name of its base preset, and the sections of a
scenario file."""

from __future__ import annotations

import hashlib
from pathlib import PurePosixPath, PureWindowsPath

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from ..control.registry import has_switches
from ..params import ALL_CONTROLLERS, Config, ControllerParams
from ..preset_data import PRESETS
from .problems import did_you_mean

#: Files every result directory carries besides the results themselves.
SCENARIO_FILE = "scenario.toml"
PROVENANCE_FILE = "provenance.json"
RESERVED_NAMES = (SCENARIO_FILE, PROVENANCE_FILE)

#: The layout of scenario files this version writes: its top-level ``schema_version``.
#: 1 (a file without the key): the layout before the key existed; 2: every section by its
#: one name (``[kinematics]``, ``[simulation]``; the former ``[linkage]`` and ``[sim]``
#: are read with a warning) and the key itself; 3: the law's table as a discriminated
#: union on its name, ``[controller.<kind>]`` for the law ``controller.kind`` names and
#: no other, the backstepping law's keys in ``[controller.backstepping]`` (an older file's
#: are read from ``[controller]``, with a warning). ``hydroknee scenario upgrade``
#: rewrites a file of an older version.
SCHEMA_VERSION = 3
#: Description of the ``schema_version`` key of scenario files.
SCHEMA_VERSION_DOC = ("layout version of the scenario file; a file without it is version "
                      f"1; this version of hydroknee writes {SCHEMA_VERSION} and reads 1 to "
                      f"{SCHEMA_VERSION}")


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=True,
                              allow_inf_nan=False)


def _safe_relative(value: str, *, allow_empty: bool) -> str:
    """``value`` if it is a relative path that stays inside its base directory."""
    if value == "":
        if allow_empty:
            return value
        raise ValueError("must not be empty")
    if "\x00" in value:
        raise ValueError("must not contain a NUL character")
    posix, windows = PurePosixPath(value), PureWindowsPath(value)
    if posix.is_absolute() or windows.is_absolute() or windows.drive or windows.root:
        raise ValueError("must be a relative path (it is absolute)")
    if ".." in posix.parts or ".." in windows.parts:
        raise ValueError("must not contain '..' (it would leave the output directory)")
    if value.startswith("~"):
        raise ValueError("must not start with '~'")
    return value


class OutputParams(_Section):
    """Where a run's files go, relative to the output directory chosen with --out."""

    directory: str = Field(
        "", description="subdirectory of --out that receives the results; empty: --out "
        "itself [relative path]")
    timeseries: str = Field(
        "timeseries.csv", description="time-series CSV of `simulate`, inside the result "
        "directory [relative path]")
    metrics: str = Field(
        "metrics.json", description="metrics JSON of `simulate`, inside the result "
        "directory [relative path]")

    @field_validator("directory")
    @classmethod
    def _directory(cls, value: str) -> str:
        return _safe_relative(value, allow_empty=True)

    @field_validator("timeseries", "metrics")
    @classmethod
    def _file(cls, value: str, info: ValidationInfo) -> str:
        _safe_relative(value, allow_empty=False)
        name = PurePosixPath(value)
        if str(name) in RESERVED_NAMES:
            raise ValueError(f"{value!r} is reserved for the run's provenance")
        if info.field_name == "metrics" and str(name) == str(
                PurePosixPath(info.data.get("timeseries", ""))):
            raise ValueError("must differ from output.timeseries")
        return value


class ValidationParams(_Section):
    """How strictly the scenario is checked before a run."""

    strict: bool = Field(
        False, description="treat warnings (the paper's stability conditions) as errors")


class Scenario(Config):
    """A complete, resolved scenario: a :class:`~hydroknee.params.Config` (every
    function that takes a configuration takes a scenario) plus the name of its base
    preset, a description, and the output and validation settings."""

    preset: str = Field(
        "paper", description="named configuration that supplies every key this file "
        f"leaves out ({', '.join(PRESETS)})")
    description: str = Field("", description="free text describing the scenario")
    output: OutputParams = OutputParams()
    validation: ValidationParams = ValidationParams()

    @field_validator("preset")
    @classmethod
    def _preset(cls, value: str) -> str:
        if value not in PRESETS:
            raise ValueError(f"unknown preset{did_you_mean(value, PRESETS)}")
        return value

    @property
    def controller_name(self) -> str:
        """The named controller whose switches this scenario has, or ``custom``."""
        return controller_name(self.controller)

    # ---- serialisation ------------------------------------------------------------------
    def to_data(self, *, every_law: bool = False) -> dict:
        """Plain nested dict, in the canonical key order (:data:`TOP_LEVEL`, then
        :data:`SECTIONS`).

        Parameters
        ----------
        every_law : bool
            Keep the tables of the laws that do not run (what a preset carries for each
            law, :class:`~hydroknee.params.ControllerParams`); by default ``[controller]``
            holds the table of its ``kind``'s law only, as a file does and as is hashed.
        """
        data = self.model_dump(mode="python")
        if not every_law:  # what runs (ControllerParams.running)
            running = self.controller.running()
            data["controller"] = {k: v for k, v in data["controller"].items() if k in running}
        return {key: data[key] for key in (*TOP_LEVEL, *SECTIONS)}

    def canonical_toml(self) -> str:
        """The canonical form: every key, fixed order, no comments (what is hashed).

        It leaves out the file's ``schema_version``: the hash names the run, whatever
        layout of file described it."""
        return tomli_w.dumps(self.to_data())

    def sha256(self) -> str:
        """SHA-256 of :meth:`canonical_toml` (hex)."""
        return hashlib.sha256(self.canonical_toml().encode("utf-8")).hexdigest()


def controller_name(controller: ControllerParams) -> str:
    """Name of the controller (a study controller or ``open-loop``) with the switches of
    ``controller``, a user's law's import path, or ``custom``."""
    if controller.kind == "python":
        return controller.python.path or "custom"
    for name, switches in ALL_CONTROLLERS.items():
        if has_switches(controller, switches):
            return name
    return "custom"


#: Scenario section -> record class: the sections of :class:`~hydroknee.params.Config`
#: (:data:`CONFIG_SECTIONS`), then ``output`` and ``validation``.
SECTIONS: dict[str, type[BaseModel]] = {
    name: info.annotation for name, info in Scenario.model_fields.items()
    if isinstance(info.annotation, type) and issubclass(info.annotation, BaseModel)}

#: The sections a :class:`~hydroknee.params.Config` holds (the simulated configuration).
CONFIG_SECTIONS: tuple[str, ...] = tuple(Config.model_fields)

#: Top-level keys of a scenario and their descriptions (from the fields).
TOP_LEVEL: dict[str, str] = {
    name: info.description or "" for name, info in Scenario.model_fields.items()
    if name not in SECTIONS}
