"""Fuzz tests of the config loader (issue 4): arbitrary TOML documents, mutations of the valid
default config, and arbitrary overrides.

Whatever the input, ``Config.from_toml_str``, ``Config.from_dict`` and ``Config.with_overrides``
either return a valid :class:`~vibrobox.Config` or raise :class:`vibrobox.ConfigError` whose
every problem names its dotted key (or says the TOML is malformed), with no pydantic text in
the message; never another exception. A valid config resolves into an engine config that the
engine accepts (checked for N <= 300, so that it stays quick) and that survives its own
``to_toml()`` round trip.

Config-loader bugs found here have deterministic reproductions at the end, marked
kept as regression tests now that they are fixed; the properties leave those inputs to them:

- P1: ``system.layers`` (or ``width`` / ``diameter``) may give N beyond the 2e8 that
  ``system.particles`` allows; the engine then refuses it under a key the user never wrote, or
  as "engine config = (JSON)".
- P2: ``run.watchdog_events`` has no upper bound; beyond 2^64 - 1 the engine refuses the JSON.
- P3: a TOML document nested a few hundred levels deep raises ``RecursionError``.
- P4: overriding a table with a value and then a key inside it (``system=3``,
  ``system.layers=2``) raises ``AttributeError`` or ``TypeError``.
- P5: a diameter so small (or a width or layer count so large) that layers × width / diameter
  overflows raises ``OverflowError``.

and engine bugs seen through the config (see crates/vibrobox-core/tests/fuzz_engine.rs):
B (placement refuses valid configs above area fraction 0.3) and E (a tall box or a tiny
diameter overflows the placement's grid: "internal error ... capacity overflow").
"""

from __future__ import annotations

import datetime
import math
import string
import traceback
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, event, given, reject, settings
from hypothesis import strategies as st
from support import HAVE_CORE, requires_core

import vibrobox as vb
from vibrobox.config import Config

# ----- what the outcome may be ---------------------------------------------------------------

#: Text that means a raw pydantic error leaked into a message.
PYDANTIC_WORDS = ("validation error", "pydantic", "errors.pydantic.dev", "Input should be",
                  "For further information", "[type=", "model_type", "Field required")

#: What a problem that concerns no single key says (the last: a --set that is not key=value).
WHOLE_FILE = ("not valid TOML", "a config must be a table", "not UTF-8", "is not a dotted key",
              "unknown key ''", "expected section.key=value")

#: Keys of a config and the tables that hold them (docs/config.md).
TABLE_KEYS: dict[str, tuple[str, ...]] = {
    "": ("version", "seed", "vibrobox_version", "system", "boundary", "piston", "collisions",
         "initial", "run", "output"),
    "system": ("layers", "particles", "diameter", "mass", "width", "gravity", "dimensions",
               "depth"),
    "boundary": ("z", "lid_gap", "height"),
    "piston": ("amplitude", "frequency", "waveform"),
    "collisions": ("law", "r0", "v0", "restitution", "tangential_restitution", "contact_time",
                   "piston", "lid"),
    "collisions.piston": ("law", "r0", "v0", "restitution", "tangential_restitution"),
    "collisions.lid": ("law", "r0", "v0", "restitution", "tangential_restitution"),
    "initial": ("speed",),
    "run": ("warmup_periods", "warmup_seconds", "measure_periods", "measure_seconds",
            "samples_per_period", "sample_interval", "blocks", "watchdog_events",
            "watchdog_seconds"),
    "output": ("snapshots", "snapshot_format", "profile_bins"),
}
#: Every dotted key of a value (not a table).
VALUE_KEYS = tuple(
    f"{table}.{key}" if table else key
    for table, keys in TABLE_KEYS.items() for key in keys
    if (f"{table}.{key}" if table else key) not in TABLE_KEYS
)


def check_error(exc: vb.ConfigError) -> None:
    """Every problem names its key in its message (or is about the whole file), and no pydantic
    text leaks."""
    text = str(exc)
    assert text, "an empty error message"
    keys = " ".join(key for key, _ in exc.problems)
    for word in PYDANTIC_WORDS:
        # A user's own key may happen to be such a word ('boundary.model_type'): naming it is right.
        assert word not in text or word in keys, f"pydantic text {word!r} in: {text}"
    assert exc.problems, text
    for key, message in exc.problems:
        assert message in text
        if key:
            # The key itself, or the part of it that is already wrong ('system.foo' of an
            # override 'system.foo.bar').
            parts = key.split(".")
            named = [".".join(parts[:k]) for k in range(len(parts), 0, -1)]
            assert any(name and name in message for name in named), (
                f"problem {message!r} does not name its key {key!r}")
        else:
            assert any(words in message for words in WHOLE_FILE), (
                f"a problem without a key: {message!r}")


def outcome(make) -> Config | None:
    """The config ``make()`` builds, or None when it raised a well-formed ConfigError. Any other
    exception propagates, and fails the test."""
    try:
        cfg = make()
    except vb.ConfigError as exc:
        check_error(exc)
        event("ConfigError")
        return None
    except OverflowError as exc:
        # Config bug P5 (reproduced below): N = round(layers * width / diameter) overflows.
        frames = traceback.extract_tb(exc.__traceback__)
        if frames and frames[-1].name == "_round_half_up":
            reject()
        raise
    assert isinstance(cfg, Config)
    event("valid config")
    return cfg


def engine_may_be_asked(cfg: Config) -> bool:
    """Small enough for the engine to be built in a test, and clear of the known bugs."""
    r = cfg.resolved
    d = cfg.system.diameter
    buckets = (cfg.system.width / d) * ((r.height + r.amplitude) / d)
    return (r.particles <= 300
            and buckets <= 1e6                      # engine bug E
            and cfg.run.watchdog_events < 2**64)    # config bug P2


def check_valid(cfg: Config) -> None:
    """What every valid config must satisfy."""
    r = cfg.resolved
    assert 1 <= r.particles
    assert 0 < r.area_fraction < 0.8
    assert math.isfinite(r.end_time) and r.sample_interval > 0
    # The resolved config, written out, reads back as the same engine config.
    again = Config.from_toml_str(cfg.to_toml())
    assert again.engine_config() == cfg.engine_config()
    if HAVE_CORE and engine_may_be_asked(cfg):
        from vibrobox import _core

        event("engine built")
        try:
            _core.Engine(cfg.engine_json())
        except _core.ConfigError as exc:
            # Engine bug B: the placement gives up above area fraction 0.3.
            assert r.area_fraction > 0.3 and "do not fit" in str(exc), str(exc)


# ----- generators -----------------------------------------------------------------------------

identifiers = st.text(string.ascii_lowercase + "_", min_size=1, max_size=12)
config_words = st.sampled_from(sorted({k for keys in TABLE_KEYS.values() for k in keys}
                                      | {t.split(".")[-1] for t in TABLE_KEYS if t}))
keys = st.one_of(config_words, identifiers, st.text(min_size=0, max_size=8))

finite_floats = st.floats(allow_nan=False, allow_infinity=False)
numbers = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.integers(),  # beyond 64 bits
    st.floats(),  # nan and inf included
    st.sampled_from([0, 1, -1, 0.0, -0.0, 1e-300, 1e300, 2**64, 2**64 - 1, 2**200,
                     float("nan"), float("inf"), -float("inf"), 5e-324]),
)
toml_scalars = st.one_of(
    numbers,
    st.booleans(),
    st.text(max_size=20),
    st.sampled_from(["constant", "mcnamara-falcon", "walls", "periodic", "piston-lid",
                     "two-parabola", ""]),
    st.datetimes(timezones=st.none() | st.just(datetime.timezone.utc)),
    st.dates(),
    st.times(),
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(keys, inner, max_size=4)),
    max_leaves=12,
)
#: Values a Python caller may pass that no TOML file holds.
python_only = st.one_of(
    st.none(), st.binary(max_size=4), st.complex_numbers(max_magnitude=10),
    st.sets(st.integers(0, 3), max_size=3), st.tuples(st.integers(), st.floats()),
    st.decimals(allow_nan=True), st.fractions(),
    st.builds(lambda x: __import__("numpy").float64(x), st.floats()),
    st.builds(lambda x: __import__("numpy").int64(x), st.integers(-(2**63), 2**63 - 1)),
    st.builds(lambda x: __import__("numpy").bool_(x), st.booleans()),
)
any_values = st.one_of(toml_values, python_only)


@st.composite
def toml_documents(draw) -> dict[str, Any]:
    """Random nested tables of random keys, often the config's own."""
    doc = draw(st.dictionaries(keys, toml_values, max_size=5))
    for table in draw(st.lists(st.sampled_from(sorted(TABLE_KEYS)[1:]), max_size=4)):
        node = doc
        for part in table.split("."):
            child = node.get(part)
            if not isinstance(child, dict):
                child = node[part] = {}
            node = child
        node.update(draw(st.dictionaries(st.one_of(config_words, keys), toml_values, max_size=4)))
    return doc


def small_base() -> dict[str, Any]:
    """The complete default config with small run lengths, as a nested dict."""
    data = Config.default().with_overrides({
        "system.layers": 0.5, "run.warmup_periods": 1.0, "run.measure_periods": 2.0,
        "run.blocks": 2}).to_dict()
    data.pop("vibrobox_version")
    return data


def set_path(data: dict[str, Any], path: str, value: Any) -> None:
    node = data
    parts = path.split(".")
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {}
        node = child
    node[parts[-1]] = value


def delete_path(data: dict[str, Any], path: str) -> None:
    node: Any = data
    parts = path.split(".")
    for part in parts[:-1]:
        node = node.get(part) if isinstance(node, dict) else None
        if node is None:
            return
    if isinstance(node, dict):
        node.pop(parts[-1], None)


def out_of_range(key: str) -> st.SearchStrategy[Any]:
    """Numbers just outside, or far outside, what a key allows (and some inside)."""
    return st.one_of(
        st.sampled_from([0, -1, 0.0, -0.0, -1e-12, 1.0000001, 1.5, 2, 3, 999, 1000, 10_000,
                         10_001, 100_000, 100_001, 2 * 10**8, 2 * 10**8 + 1, 2**63, 2**64,
                         1e-300, 1e300, float("nan"), float("inf"), -float("inf")]),
        st.floats(min_value=-2.0, max_value=2.0),
        st.integers(-5, 50),
    )


@st.composite
def mutated_defaults(draw, values: st.SearchStrategy[Any] = toml_values) -> dict[str, Any]:
    """The valid default config with a few keys changed, removed or added."""
    data = small_base()
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["value", "range", "delete", "unknown", "table"]))
        key = draw(st.sampled_from(VALUE_KEYS))
        if kind == "value":
            set_path(data, key, draw(values))
        elif kind == "range":
            set_path(data, key, draw(out_of_range(key)))
        elif kind == "delete":
            delete_path(data, key)
        elif kind == "unknown":
            table = draw(st.sampled_from(sorted(TABLE_KEYS)))
            set_path(data, f"{table}.{draw(identifiers)}" if table else draw(identifiers),
                     draw(toml_scalars))
        else:
            table = draw(st.sampled_from(sorted(TABLE_KEYS)[1:]))
            set_path(data, table, draw(values))
    return data


def toml_text(data: dict[str, Any]) -> str | None:
    try:
        return tomli_w.dumps(data)
    except (TypeError, ValueError):
        return None  # not representable in TOML (a None, a mixed array on old tomli_w, ...)


FUZZ = settings(max_examples=500, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ----- properties ----------------------------------------------------------------------------


@FUZZ
@given(toml_documents())
def test_arbitrary_toml_documents(doc: dict[str, Any]) -> None:
    text = toml_text(doc)
    assume(text is not None)
    cfg = outcome(lambda: Config.from_toml_str(text))
    if cfg is not None:
        check_valid(cfg)


@FUZZ
@given(st.text(alphabet=st.sampled_from(list("[]{}=.,\"'#\n =-+_0123456789abcenfilstrux\\")),
               max_size=80))
def test_arbitrary_text(text: str) -> None:
    cfg = outcome(lambda: Config.from_toml_str(text))
    if cfg is not None:
        check_valid(cfg)


@FUZZ
@given(mutated_defaults())
def test_mutated_default_config_as_toml(data: dict[str, Any]) -> None:
    text = toml_text(data)
    assume(text is not None)
    cfg = outcome(lambda: Config.from_toml_str(text))
    if cfg is not None:
        assume(cfg.resolved.particles <= 2 * 10**8)  # config bug P1
        check_valid(cfg)


@FUZZ
@given(mutated_defaults(any_values))
def test_mutated_default_config_as_dict(data: dict[str, Any]) -> None:
    cfg = outcome(lambda: Config.from_dict(data))
    if cfg is not None:
        assume(cfg.resolved.particles <= 2 * 10**8)  # config bug P1
        check_valid(cfg)


@FUZZ
@given(st.one_of(any_values, st.dictionaries(st.one_of(st.integers(), st.none(), keys),
                                             any_values, max_size=3)))
def test_from_dict_of_anything(data: Any) -> None:
    cfg = outcome(lambda: Config.from_dict(data))
    if cfg is not None:
        check_valid(cfg)


def table_then_key_inside(overrides: dict[str, Any]) -> bool:
    """Whether a table is overridden by a non-table before a key inside it (config bug P4)."""
    seen: set[str] = set()
    for key, value in overrides.items():
        parts = key.split(".")
        if any(".".join(parts[:k]) in seen for k in range(1, len(parts))):
            return True
        if not isinstance(value, dict):
            seen.add(key)
    return False


dotted_keys = st.one_of(
    st.sampled_from(VALUE_KEYS),
    st.sampled_from(sorted(TABLE_KEYS)[1:]),
    st.builds(lambda a, b: f"{a}.{b}", st.sampled_from(sorted(TABLE_KEYS)[1:]), keys),
    st.builds(lambda a: f"{a}.x", st.sampled_from(VALUE_KEYS)),
    st.sampled_from(["", ".", "system.", ".layers", "system..layers", "seed.x", "a.b.c",
                     "collisions.piston.lid.r0"]),
    keys,
)


@FUZZ
@given(st.dictionaries(dotted_keys, st.one_of(any_values, out_of_range("")), min_size=1,
                       max_size=4))
def test_arbitrary_overrides(overrides: dict[str, Any]) -> None:
    assume(not table_then_key_inside(overrides))  # config bug P4
    base = Config.from_dict(small_base())
    cfg = outcome(lambda: base.with_overrides(overrides))
    if cfg is not None:
        assume(cfg.resolved.particles <= 2 * 10**8)  # config bug P1
        check_valid(cfg)


@settings(max_examples=150, deadline=None)
@given(st.fixed_dictionaries({}, optional={
    "system.particles": st.integers(1, 300),
    "system.diameter": st.floats(5e-4, 5e-3),
    "system.width": st.floats(0.01, 0.3),
    "system.gravity": st.sampled_from([0.0, 9.8]) | st.floats(-20, 20),
    "boundary.z": st.sampled_from(["piston-lid", "walls", "periodic"]),
    "boundary.lid_gap": st.floats(0.0, 0.05),
    "piston.amplitude": st.floats(0.0, 0.03),
    "piston.frequency": st.floats(5.0, 60.0),
    "collisions.law": st.sampled_from(["constant", "mcnamara-falcon"]),
    "collisions.restitution": st.floats(0.3, 1.0),
    "collisions.r0": st.floats(0.5, 1.0),
    "collisions.v0": st.floats(0.05, 1.0),
    "collisions.tangential_restitution": st.floats(-1.0, 1.0),
    "collisions.contact_time": st.sampled_from([0.0, 1e-6, 1e-5, 1e-4]),
    "collisions.piston.law": st.sampled_from(["constant", "mcnamara-falcon"]),
    "collisions.lid.restitution": st.floats(0.3, 1.0),
    "run.warmup_seconds": st.floats(0.0, 0.2),
    "run.measure_seconds": st.floats(0.05, 0.5),
    "run.sample_interval": st.floats(1e-3, 1e-2),
    "output.snapshots": st.integers(0, 3),
}))
def test_plausible_overrides_give_configs_the_engine_takes(overrides: dict[str, Any]) -> None:
    # Mostly valid: here a valid config is the common outcome, and the engine must take it.
    base = Config.from_dict(small_base())
    cfg = outcome(lambda: base.with_overrides(overrides))
    if cfg is not None:
        check_valid(cfg)


# ----- reproductions of the config-loader bugs found -------------------------------------------


@requires_core
@pytest.mark.parametrize("overrides", [{"system.layers": 1e7}, {"system.layers": 1e300},
                                       {"system.diameter": 1e-300}])
def test_layers_giving_too_many_disks_are_refused_by_name(overrides: dict[str, Any]) -> None:
    # N = round(n L / d) is not held to system.particles' range: 1e7 layers give N = 1e9, which
    # the engine refuses as "system.particles = 1000000000" (a key the user did not give);
    # 1e300 layers give "engine config = (JSON): invalid type: floating point `1e+302`".
    with pytest.raises(vb.ConfigError) as info:
        Config.default().with_overrides(overrides)
    assert any(key in ("system.layers", "system.diameter") for key in info.value.keys)


@requires_core
def test_huge_watchdog_events_are_refused_by_name() -> None:
    # Accepted by the config; the engine then says "engine config = (JSON): invalid type:
    # floating point `1.8446744073709552e+19`, expected u64".
    with pytest.raises(vb.ConfigError) as info:
        Config.default().with_overrides({"run.watchdog_events": 2**64})
    assert info.value.keys == ["run.watchdog_events"]


@pytest.mark.parametrize("text", ["a = " + "[" * 600 + "]" * 600,
                                  "a = " + "{b = " * 600 + "1" + "}" * 600,
                                  "[system]\nlayers = " + "[" * 450 + "]" * 450])
def test_deeply_nested_toml_is_a_config_error(text: str) -> None:
    # A 2 kB file: tomllib (or the error formatting) recurses past Python's limit, and
    # RecursionError escapes from_toml_str (the CLI prints a traceback and exits 1).
    with pytest.raises(vb.ConfigError):
        Config.from_toml_str(text)


@pytest.mark.parametrize("overrides", [{"collisions": None, "collisions.law": "constant"},
                                       {"system": 3, "system.layers": 2}])
def test_override_of_a_table_then_of_a_key_in_it(overrides: dict[str, Any]) -> None:
    # with_overrides walks into the value it has just set: "TypeError: 'NoneType' object does
    # not support item assignment", "AttributeError: 'int' object has no attribute 'pop'"
    # escape, and on the command line (--set system=3 --set system.layers=2) a traceback.
    with pytest.raises(vb.ConfigError):
        Config.default().with_overrides(overrides)


@pytest.mark.parametrize("overrides", [{"system.diameter": 1e-320},
                                       {"system.layers": 1e300, "system.width": 1e300}])
def test_overflowing_disk_count_is_a_config_error(overrides: dict[str, Any]) -> None:
    # _round_half_up(inf): "OverflowError: cannot convert float infinity to integer".
    with pytest.raises(vb.ConfigError):
        Config.default().with_overrides(overrides)


@requires_core
def test_a_tall_valid_box_is_built() -> None:
    cfg = Config.default().with_overrides({"boundary.lid_gap": 1e300})
    vb.Simulation(cfg)  # EngineError: internal error in vibrobox-core: capacity overflow
