"""Campaign files written as strings against the repository's own scenarios, on a short stretch of the
paper's KLAF route (Hangar 1 to the first hold-short, 219 m) so each sample runs in about a second."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
SHORT_ROUTE = 'route.to = "HS 05/23 A#24"'


def campaign_text(
    scenario: str,
    parameters: str,
    *,
    method: str = "random",
    samples: int | None = 10,
    seed: int = 1,
    extra: str = "",
    fixed=(SHORT_ROUTE,),
    name: str = "test",
) -> str:
    lines = [f'name = "{name}"', f'scenario = "{SCENARIOS / scenario}"', f'method = "{method}"', f"seed = {seed}"]
    if samples is not None:
        lines.append(f"samples = {samples}")
    if fixed:
        lines.append("set = [" + ", ".join(repr(s) for s in fixed) + "]")
    return "\n".join(lines) + "\n" + extra + parameters
