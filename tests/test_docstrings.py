"""The package is documented in one grammar, numpydoc: every public function and class of every
module of dynplat_fmu has a docstring, and each argument of its signature (for a class, of its
constructor) has an entry `name : type` in its "Parameters" section (`*args`, `**kwargs` may
go without a type), in the form python-control's tests/docstrings_test.py checks. Google-style
`Args:` sections are refused.

A dataclass field may instead be documented by the comment on its declaration line, or by the
description its declaration carries (core/declare.py, the parameter tables of core/). A class
that inherits its constructor is documented where the constructor is defined. Members that
answer to a protocol (the FMU slaves' FMI methods, the master's observers) are documented by
that protocol and not checked. So are the parameters of the CLI's command protocol: each module
registered in dynplat_fmu.cli.COMMANDS defines add_arguments(parser) and run(args), whose
parameters cli/__init__.py documents once (a Parameters section repeated in a dozen modules would
say the same two lines each time and drift); each still needs a docstring of its own, and
test_command_protocol keeps the exemption to exactly those two signatures.

Methods are checked too: every public method (name without a leading underscore) a public class
defines itself, its staticmethods and classmethods alike, has a docstring of its own (an
override does not borrow its base's) with an entry for each argument; a property's getter needs
a docstring only. A method that answers to a protocol documented once needs a docstring but no
Parameters section, the same exemption as the CLI's commands, registered in METHOD_PROTOCOLS
with its exact signature; test_method_protocols keeps it to exactly those signatures and checks
that the place documenting the protocol names each method:

* the FMI 2.0 functions pythonfmu calls on a slave (setup_experiment, do_step, get_real, ...:
  FMI's own arguments, named in DynplatSlave's docstring, fmi/slave.py);
* the template hooks a concrete slave implements (create, initial_outputs, advance), documented
  once where DynplatSlave declares them;
* the master's observers (start, step_finished, finish), documented once in master/observers.py.
"""
import dataclasses
import importlib
import inspect
import pkgutil
import re

import pytest

from pythonfmu.fmi2slave import Fmi2Slave

import dynplat_fmu
from dynplat_fmu.cli import COMMANDS
from dynplat_fmu.fmi.slave import DynplatSlave
from dynplat_fmu.master import observers

# Every module of the package, found rather than listed: a new module is checked without an edit here.
MODULES = [importlib.import_module(m.name) for m in pkgutil.walk_packages(dynplat_fmu.__path__, "dynplat_fmu.")
           if not m.name.endswith(".__main__")]   # a __main__ runs its command when imported

# The CLI's command protocol (documented in cli/__init__.py): function name -> its parameters.
_PROTOCOL = {"add_arguments": ("parser",), "run": ("args",)}
_COMMAND_MODULES = tuple(f"dynplat_fmu.cli.{command}" for command in COMMANDS)

# Methods that answer to a protocol documented once: (the object whose docstring documents it,
# which classes answer to it, method name -> its parameters, without self).
METHOD_PROTOCOLS = {
    "FMI 2.0 through pythonfmu": (DynplatSlave, lambda cls: issubclass(cls, Fmi2Slave), {
        "setup_experiment": ("start_time", "stop_time", "tolerance"),
        "enter_initialization_mode": ("*args",),
        "do_step": ("current_time", "step_size"),
        **{f"get_{t}": ("vrs",) for t in ("real", "integer", "boolean", "string")},
        **{f"set_{t}": ("vrs", "values") for t in ("real", "integer", "boolean", "string")}}),
    "a slave's template hooks": (DynplatSlave, lambda cls: issubclass(cls, DynplatSlave) and cls is not DynplatSlave, {
        "create": ("parameters",), "initial_outputs": ("inputs",), "advance": ("t", "h", "inputs")}),
    "the master's observers": (observers, lambda cls: cls.__module__ == observers.__name__, {
        "start": ("execution",), "step_finished": ("execution",), "finish": ("execution", "completed")}),
}


def public(module, kinds=(inspect.isfunction, inspect.isclass)):
    """The functions and classes defined in `module` whose names have no leading underscore."""
    return [obj for name, obj in vars(module).items()
            if not name.startswith("_") and any(kind(obj) for kind in kinds)
            and getattr(obj, "__module__", None) == module.__name__]


def _commented_fields(cls) -> set[str]:
    """The dataclass fields of cls whose declaration line (in cls or the dataclass of the package
    it inherits them from) carries a comment, or that are declared with a description
    (core/declare.py's `quantity`, which also writes the port's)."""
    if not dataclasses.is_dataclass(cls):
        return set()
    source = "\n".join(inspect.getsource(c) for c in cls.__mro__ if c is cls or (
        dataclasses.is_dataclass(c) and c.__module__.startswith(dynplat_fmu.__name__)))
    return {f.name for f in dataclasses.fields(cls)
            if f.metadata.get("description")
            or re.search(rf"^\s+{re.escape(f.name)}\s*:[^\n#]*#\s*\S", source, re.MULTILINE)}


def _entry(name: str, star: str) -> re.Pattern:
    """A numpydoc Parameters entry naming `name` (alone or in a comma list: `lo, hi : float`);
    `*args` and `**kwargs` may stand without a type."""
    other = r"\**\w+"
    names = rf"(?:{other}\s*,\s*)*{re.escape(star + name)}(?:\s*,\s*{other})*"
    return re.compile(rf"^\s*{names}\s*(?::|$)" if star else rf"^\s*{names}\s*:", re.MULTILINE)


def _parameters(function) -> tuple[str, ...]:
    """The parameters of function as its documentation names them (`*args`), without self or cls."""
    star = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return tuple(star.get(p.kind, "") + name for name, p in inspect.signature(function).parameters.items()
                 if name not in ("self", "cls"))


def methods(cls) -> list[tuple[str, object]]:
    """(name, function) of the public methods cls defines itself: a staticmethod's or
    classmethod's function, a property's getter."""
    found = []
    for name, member in vars(cls).items():
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        elif isinstance(member, property):
            member = member.fget
        if not name.startswith("_") and inspect.isfunction(member):
            found.append((name, member))
    return found


def _protocol(cls, name: str):
    """The METHOD_PROTOCOLS entry method `name` of cls answers to, or None."""
    return next((protocol for protocol, (_, answers, signatures) in METHOD_PROTOCOLS.items()
                 if name in signatures and answers(cls)), None)


def undocumented(obj, protocol: tuple[str, ...] | None = None) -> list[str]:
    """What obj's documentation misses: "docstring", "Args:" for a Google-style section, or the
    arguments of its signature (for a class, of its constructor) that have no numpydoc entry
    and are not dataclass fields documented at their declaration. A function whose parameters
    are exactly `protocol`'s is documented by the protocol and needs a docstring only; a
    function's own docstring counts, not one inspect.getdoc would borrow from a base class."""
    doc = (inspect.getdoc(obj) if inspect.isclass(obj) else inspect.cleandoc(obj.__doc__ or "")) or ""
    if not doc.strip():
        return ["docstring"]
    if re.search(r"^\s*Args:\s*$", doc, re.MULTILINE):
        return ["Args:"]
    if getattr(obj, "__module__", None) in _COMMAND_MODULES and getattr(obj, "__name__", None) in _PROTOCOL:
        return []   # a command's protocol function: its parameters are documented in cli/__init__.py
    if protocol is not None and _parameters(obj) == protocol:
        return []   # a protocol's method: its parameters are documented where the protocol is
    function = obj
    if inspect.isclass(obj):
        owner = next((c for c in obj.__mro__ if "__init__" in vars(c)), object)
        if owner is not obj or not inspect.isfunction(obj.__init__):
            return []   # documented where it is defined (or a builtin's, e.g. an exception's)
        function = obj.__init__
        if not dataclasses.is_dataclass(obj):
            doc += "\n" + (inspect.getdoc(obj.__init__) or "")
        else:   # a field is documented where it is declared, also in a base dataclass
            doc += "".join("\n" + (c.__doc__ or "") for c in obj.__mro__[1:] if dataclasses.is_dataclass(c))
    named = _commented_fields(obj) if inspect.isclass(obj) else set()
    missing = []
    for name, p in inspect.signature(function).parameters.items():
        if name in ("self", "cls") or name.startswith("_") or name in named:
            continue
        star = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "")
        if not _entry(name, star).search(doc):
            missing.append(star + name)
    return missing


CHECKED = [obj for module in MODULES for obj in public(module)]
METHODS = [(cls, name, function) for cls in CHECKED if inspect.isclass(cls) for name, function in methods(cls)]


@pytest.mark.parametrize("obj", CHECKED, ids=lambda obj: f"{obj.__module__}.{obj.__qualname__}")
def test_public_api_is_documented(obj):
    missing = undocumented(obj)
    assert not missing, f"{obj.__module__}.{obj.__qualname__}: undocumented {', '.join(missing)}"


@pytest.mark.parametrize("cls, name, function", METHODS,
                         ids=[f"{cls.__module__}.{cls.__qualname__}.{name}" for cls, name, _ in METHODS])
def test_public_methods_are_documented(cls, name, function):
    protocol = _protocol(cls, name)
    missing = undocumented(function, METHOD_PROTOCOLS[protocol][2][name] if protocol else None)
    assert not missing, f"{cls.__module__}.{cls.__qualname__}.{name}: undocumented {', '.join(missing)}"


@pytest.mark.parametrize("protocol", METHOD_PROTOCOLS)
def test_method_protocols(protocol):
    """Each method exempted as a protocol's has exactly the protocol's signature (otherwise it
    needs its own Parameters), and the protocol's documentation names it."""
    where, answers, signatures = METHOD_PROTOCOLS[protocol]
    answering = [(cls, name, function) for cls, name, function in METHODS if name in signatures and answers(cls)]
    assert answering, f"{protocol}: no method answers to it, so its exemption is dead"
    for cls, name, function in answering:
        assert _parameters(function) == signatures[name], (
            f"{cls.__qualname__}.{name}{_parameters(function)}: not the signature of {protocol} "
            f"{signatures[name]}, so it needs its own Parameters")
    documentation = inspect.getdoc(where) or ""
    for name in signatures:
        assert re.search(rf"\b{name}\b", documentation), f"{protocol}: {where.__name__}'s docstring does not name {name}"


@pytest.mark.parametrize("name", _COMMAND_MODULES)
def test_command_protocol(name):
    module = importlib.import_module(name)
    for function, parameters in _PROTOCOL.items():
        assert tuple(inspect.signature(getattr(module, function)).parameters) == parameters, (
            f"{name}.{function}: not the protocol cli/__init__.py documents, so it needs its own Parameters")


def test_the_check_can_fail():
    def documented(speed, gain, *rest, **options):
        """Scale speed by gain.

        Parameters
        ----------
        speed : float
            m/s.
        gain : float
            1.
        *rest
            Ignored.
        **options
            Ignored.
        """

    def pair(lo, hi):
        """A range.

        Parameters
        ----------
        lo, hi : float
            Its bounds.
        """

    def prose(speed, gain):
        """Scale speed (m/s) by gain (1): named in prose only."""

    def google(speed):
        """Scale speed.

        Args:
            speed: m/s.
        """

    def bare(speed):
        pass

    @dataclasses.dataclass
    class Table:
        """A parameter table."""
        mass: float = 1.0   # kg
        length: float = 2.0

    class Block:
        """A block."""

        def step(self, t, u):
            """Advance to time t (s) with input u (m): named in prose only."""

        @classmethod
        def given(cls, limit):
            """A block for a limit (m): named in prose only."""

        @staticmethod
        def documented(speed):
            """Check a speed.

            Parameters
            ----------
            speed : float
                m/s.
            """

        @property
        def bare(self):
            pass

        def advance(self, t, h, inputs):
            """A protocol's method: its arguments are documented where the protocol is."""

        def _private(self, x):
            pass

    class Override(Block):
        """A block whose `documented` borrows no docstring from Block's."""

        def documented(self, speed):
            pass

    hook = ("t", "h", "inputs")
    assert {name: undocumented(f, hook if name == "advance" else None) for name, f in methods(Block)} == {
        "step": ["t", "u"], "given": ["limit"], "documented": [], "bare": ["docstring"], "advance": []}
    assert undocumented(Block.advance) == ["t", "h", "inputs"]           # not registered: checked
    assert undocumented(Block.advance, ("t", "dt", "inputs")) == ["t", "h", "inputs"]   # another signature
    assert methods(Override) == [("documented", Override.documented)]
    assert undocumented(Override.documented) == ["docstring"]
    assert undocumented(documented) == []
    assert undocumented(pair) == []
    assert undocumented(prose) == ["speed", "gain"]
    assert undocumented(google) == ["Args:"]
    assert undocumented(bare) == ["docstring"]
    assert undocumented(Table) == ["length"]
