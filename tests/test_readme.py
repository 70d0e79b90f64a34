"""The README: every public name it uses is current, and every Python example runs.

Names: the README shows only current names (renamed ones keep working for a release, with
a ``DeprecationWarning``); each ``ja.…`` attribute chain in its text is resolved with the
deprecation warning turned into an error, so a rename that forgets the README fails here.

Examples: the README's ```python blocks run in order in one namespace, as a reader types
them into one session, inside a temporary folder (x64 is on, from conftest). A block that
raises fails its test. The harness is explicit:

- ``SUBSTITUTIONS`` shrinks sizes (a 10 000-flight sweep to a few flights), each
  substitution asserted to apply exactly once;
- the DAVE-ML block reads NASA's F-16 files, linked into the folder from
  ``../shared/nesc``; it is skipped only when they are absent;
- the identification block reads ``flight.csv``: the test writes it first from a short
  flight of the README's own trainer (elevator and aileron doublets, in the units the block
  declares: α in degrees, q in deg/s, airspeed in knots) and checks that the fit gives
  back the trainer's derivatives.
"""

import ast
import os
import re
import tomllib
import warnings
from pathlib import Path

import jax
import numpy as np
import pytest

import jaxaero as ja

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
TEXT = README.read_text(encoding="utf-8")
NAMES = sorted(set(re.findall(r"\bja\.([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)",
                              TEXT)))  # fmt: skip


def test_the_readme_names_something():
    assert len(NAMES) > 10  # the pattern still matches the README's style


@pytest.mark.parametrize("name", NAMES)
def test_readme_name_resolves_without_deprecation(name):
    obj = ja
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        for part in name.split("."):
            assert hasattr(obj, part), f"README names ja.{name}, but {part!r} does not exist"
            obj = getattr(obj, part)


# --------------------------------------------------------------------------- the examples


def _blocks(text: str) -> list[tuple[str, str]]:
    """``(section heading, code)`` of each ```python block, in order."""
    out, heading = [], ""
    for part in re.split(r"^(## .*|```python\n(?:.*\n)*?```)$", text, flags=re.M):
        if part.startswith("## "):
            heading = part[3:].strip()
        elif part.startswith("```python"):
            out.append((heading, part.removeprefix("```python\n").removesuffix("```")))
    return out


BLOCKS = _blocks(TEXT)
IDS = [heading for heading, _ in BLOCKS]

#: Sizes the test shrinks: section -> [(README text, what the test runs instead)].
SUBSTITUTIONS = {
    "Sweeps from Python": [("n=10_000", "n=6")],
}

F16_FILES = ("F16_aero.dml", "F16_prop.dml", "F16_inertia.dml")
F16_DIR = Path("nesc", "models", "F16_package", "F16_S119_source")


def _substituted(heading: str, code: str) -> str:
    for old, new in SUBSTITUTIONS.get(heading, []):
        assert code.count(old) == 1, f"README section {heading!r} no longer has {old!r} once"
        code = code.replace(old, new)
    return code


def test_the_examples_are_found_and_the_substitutions_apply():
    assert IDS[0] == "Ten lines"  # a section may hold several blocks: pytest numbers their ids
    assert {
        "A 6-DoF flight: trim, then fly",
        "Your own aircraft",
        "DAVE-ML (AIAA S-119) models",
        "Sweeps from Python",
        "Identification from flight logs",
    } <= set(IDS)
    assert set(SUBSTITUTIONS) <= set(IDS)
    for heading, code in BLOCKS:
        _substituted(heading, code)


def _write_flight_csv(ns: dict, folder: Path) -> None:
    """``flight.csv``: the README's trainer, trimmed, flown for 5 s with an elevator doublet
    and an aileron pulse; the signals ideal sensors read, α in degrees, q in deg/s and the
    airspeed in knots (1 kt = 1852/3600 m/s), the rest SI."""
    model = ja.SixDofSequential(ns["aircraft"])
    trimmed = ns["trimmed"]
    ts = np.linspace(0.0, 5.0, 101)
    doublet = 0.03 * (((ts > 1.0) & (ts < 2.0)) * 1.0 - ((ts >= 2.0) & (ts < 3.0)))
    pulse = 0.03 * ((ts > 3.0) & (ts < 3.8))
    i = trimmed.inputs
    inputs = ja.SixDofInputs(float(i.elevator) + doublet, float(i.aileron) + pulse,
                             float(i.rudder) + 0.0 * ts, float(i.throttle) + 0.0 * ts)  # fmt: skip
    schedule = ja.controls.Schedule(ts, inputs)
    traj = ja.simulate(model, trimmed.state, t1=5.0, ts=ts, controls=schedule)
    assert bool(traj.success)
    frame = ja.FlightLog.from_trajectory(traj).to_dataframe()
    frame["alpha"] = np.degrees(frame["alpha"])
    frame["q"] = np.degrees(frame["q"])
    frame["airspeed"] = frame["airspeed"] / (1852.0 / 3600.0)
    frame.to_csv(folder / "flight.csv", index=False)


def _check_fit(ns: dict) -> None:
    """The noise-free log gives back the trainer's derivatives."""
    fit, aero = ns["fit"], ns["aircraft"].aero
    assert bool(fit.success)
    for name in ("CL_alpha", "Cm_alpha", "Cm_q", "Cm_de"):
        estimate = [v for k, v in fit.values.items() if k.split(".")[-1] == name]
        assert len(estimate) == 1, (name, list(fit.values))
        np.testing.assert_allclose(estimate[0], getattr(aero, name), rtol=1e-3, err_msg=name)


class Session:
    """The README's examples run in order in one namespace, in one folder."""

    def __init__(self, folder: Path, shared_dir):
        self.folder, self.ns, self.done = folder, {"__name__": "readme"}, {}
        self.nesc = None if shared_dir is None else shared_dir / F16_DIR

    def _prepare(self, heading: str):
        """Set up what a block needs; a reason to skip it, or None."""
        if heading.startswith("DAVE-ML"):
            if self.nesc is None or not all((self.nesc / f).is_file() for f in F16_FILES):
                return "NASA's DAVE-ML F-16 files (../shared/nesc) are not here"
            for f in F16_FILES:
                if not (self.folder / f).exists():
                    (self.folder / f).symlink_to(self.nesc / f)
        if heading.startswith("Identification"):
            _write_flight_csv(self.ns, self.folder)
        return None

    def _run(self, index: int):
        heading, code = BLOCKS[index]
        cwd = os.getcwd()
        os.chdir(self.folder)
        try:
            skip = self._prepare(heading)
            if skip is None:
                exec(
                    compile(_substituted(heading, code), f"README.md [{heading}]", "exec"), self.ns
                )
                if heading.startswith("Identification"):
                    _check_fit(self.ns)
            return skip
        finally:
            os.chdir(cwd)

    def _ensure(self, k: int) -> None:
        if k in self.done:
            return
        try:
            skip = self._run(k)
        except Exception as e:  # noqa: BLE001 - kept, and raised by the block's own test
            self.done[k] = ("failed", e)
            return
        self.done[k] = ("skipped", skip) if skip else ("passed", None)

    def run_through(self, index: int) -> None:
        """Run the blocks up to ``index`` that have not run yet; raise (or skip) for
        ``index`` as it did."""
        for k in range(index):
            self._ensure(k)
            if self.done[k][0] == "failed":
                raise RuntimeError(f"the README block {BLOCKS[k][0]!r} before this one failed")
        self._ensure(index)
        state, detail = self.done[index]
        if state == "failed":
            raise detail
        if state == "skipped":
            pytest.skip(detail)


@pytest.fixture(scope="module")
def session(tmp_path_factory, shared_dir):
    return Session(tmp_path_factory.mktemp("readme"), shared_dir)


#: Blocks left out of ``pytest -m "not slow"``: each compiles trims, a fit or a sweep. On 2
#: busy cores (load 8), cold / warm compilation cache: 6-DoF 104 / 45 s, own aircraft
#: 79 / 21 s, sweep 69 / 17 s, fit 119 / 38 s. The DAVE-ML block (3-9 s) would pull the ones
#: before it in. "Ten lines" (29 / 17 s) stays in the quick subset.
SLOW = set(IDS[1:])


@pytest.mark.parametrize(
    "index",
    [
        pytest.param(i, id=h, marks=[pytest.mark.slow] if h in SLOW else [])
        for i, h in enumerate(IDS)
    ],
)
def test_readme_example_runs(session, index):
    session.run_through(index)


def test_the_fit_doc_example_is_the_readme_aircraft():
    """docs/fit_toml.md's first example says it is the README's trainer: it builds the same
    ``Aircraft`` (every leaf) as the README's ``aircraft = ja.aircraft.Aircraft(...)``
    statement, run alone."""
    from jaxaero._config._aircraft import aircraft_from_config

    code = dict(BLOCKS)["Your own aircraft"]
    (statement,) = [
        node
        for node in ast.parse(code).body
        if isinstance(node, ast.Assign) and ast.unparse(node.targets[0]) == "aircraft"
    ]
    ns = {"ja": ja, "jnp": jax.numpy}
    exec(compile(ast.Module([statement], []), "README.md", "exec"), ns)
    doc = (ROOT / "docs" / "fit_toml.md").read_text(encoding="utf-8")
    first = re.search(r"```toml\n(.*?)```", doc, re.S).group(1)
    from_toml = aircraft_from_config(tomllib.loads(first)["aircraft"])
    assert jax.tree.structure(from_toml) == jax.tree.structure(ns["aircraft"])
    for a, b in zip(jax.tree.leaves(from_toml), jax.tree.leaves(ns["aircraft"]), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-15, atol=0.0)
