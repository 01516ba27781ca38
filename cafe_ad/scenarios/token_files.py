"""Token files in the formats users bring: CAFE-AD's ``token_list.txt`` (one token a line) and a
devkit ``scenario_filter`` YAML with ``scenario_tokens``; both written and read.

The YAML is the devkit's ``ScenarioFilter`` config (``_target_`` and every field of the
dataclass, the unused ones null), so it drops into a nuplan-devkit ``scenario_filter`` config
group as is; ``read_scenario_filter_tokens`` reads the ``scenario_tokens`` of such a file,
whether written here or published (e.g. a Test14-hard list). Entries may be plain tokens or
the devkit's ``"log_name, token"`` pairs (``expand_scenarios`` style); the token is kept.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import yaml

from cafe_ad.nuplan.errors import NuPlanFormatError

SCENARIO_FILTER_TARGET = "nuplan.planning.scenario_builder.scenario_filter.ScenarioFilter"
# ScenarioFilter's fields besides scenario_tokens (nuplan-devkit), written null / as the devkit's defaults
_FILTER_FIELDS = {
    "scenario_types": None,
    "log_names": None,
    "map_names": None,
    "num_scenarios_per_type": None,
    "limit_total_scenarios": None,
    "timestamp_threshold_s": None,
    "ego_displacement_minimum_m": None,
    "expand_scenarios": False,
    "remove_invalid_goals": True,
    "shuffle": False,
}


def _check_token(path: Path, where: str, token: str) -> str:
    tok = token.strip().lower()
    try:
        bytes.fromhex(tok)
    except ValueError:
        raise NuPlanFormatError(path, f"{where}: not a hex token: {token!r}") from None
    if not tok:
        raise NuPlanFormatError(path, f"{where}: empty token")
    return tok


def read_token_list(path: str | Path) -> list[str]:
    """Tokens of a list file, lower-cased: a scenario-filter YAML (``.yaml``/``.yml``) or one token
    a line (blank lines and '#' comments ignored)."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml"):
        return read_scenario_filter_tokens(path)
    out: list[str] = []
    for i, raw in enumerate(path.read_text().splitlines(), 1):
        tok = raw.split("#", 1)[0].strip()
        if tok:
            out.append(_check_token(path, f"line {i}", tok))
    return out


def write_token_list(path: Path, tokens: Sequence[str], header: str = "") -> None:
    """One token a line (CAFE-AD's ``token_list.txt``); ``header`` lines become '#' comments."""
    lines = [f"# {h}" for h in header.splitlines() if h] + [str(t) for t in tokens]
    Path(path).write_text("\n".join(lines) + "\n")


def write_scenario_filter(path: Path, tokens: Sequence[str]) -> None:
    doc = {"_target_": SCENARIO_FILTER_TARGET, "_convert_": "all", "scenario_tokens": [str(t) for t in tokens]}
    doc.update(_FILTER_FIELDS)
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def read_scenario_filter_tokens(path: Path) -> list[str]:
    """The ``scenario_tokens`` of a devkit scenario-filter YAML, lower-cased, in file order."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise NuPlanFormatError(path, f"not valid YAML: {err}") from None
    if not isinstance(doc, dict) or "scenario_tokens" not in doc:
        raise NuPlanFormatError(path, "not a scenario filter: no 'scenario_tokens' key")
    raw = doc["scenario_tokens"]
    if not isinstance(raw, list):
        raise NuPlanFormatError(path, f"'scenario_tokens' must be a list, got {type(raw).__name__}")
    out = []
    for i, entry in enumerate(raw):
        text = str(entry)
        out.append(_check_token(path, f"scenario_tokens[{i}]", text.rsplit(",", 1)[-1]))
    return out
