"""The base class of every behaviour usable from tree YAML: :class:`AceBehaviour`.

What it is: a py_trees behaviour with py_trees ports (:class:`py_trees.ports.PortsMixin`), a
registered snake_case ``NAME``, a frozen-dataclass ``Params`` its YAML ``params`` are checked
against, and ``DEFAULT_KEYS`` naming the blackboard key each port uses when the YAML does not
remap it. ``__init__`` is light (no world, no I/O), so a tree can be built, validated and drawn
with nothing attached; subclasses override ``setup / initialise / update / terminate`` only,
and ``update()`` never blocks. What it is not: the YAML loader or the tree builder
(:mod:`ace_bt.tree.spec`, :mod:`ace_bt.tree.build`).

A minimal behaviour::

    @dataclass(frozen=True)
    class SayParams:
        text: str = "hello"

    class Say(AceBehaviour):
        NAME = "say"
        Params = SayParams
        INPUT_PORTS = {}
        OUTPUT_PORTS = {"utterance": PortInformation(str)}
        DEFAULT_KEYS = {"utterance": "/hri/say"}

        def update(self):
            self._set_output("utterance", self.params.text)
            return py_trees.common.Status.SUCCESS

Read inputs with ``self.get_input(port)`` (py_trees: raises when the key holds no data, or
None) or ``self.read(port, default)`` (never raises; for runner keys that may hold None, such
as ``/error`` or ``/hri/reply``); write outputs with ``self._set_output(port, value)``.

The same class is built from py_trees' XML format (:func:`ace_bt.tree.to_xml`): there each
parameter is one attribute holding its value as JSON (strings may be written bare), and the
parser hands them to ``__init__`` as keyword strings.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from typing import Any, ClassVar

import py_trees
from py_trees.ports import PortInformation, PortsMixin

from ace_bt.stages import NoParams
from ace_bt.validation import build_dataclass, check_type

__all__ = ["AceBehaviour", "PortInformation", "decode_xml_params", "encode_xml_param"]


class AceBehaviour(PortsMixin, py_trees.behaviour.Behaviour, register=False):
    """A py_trees behaviour with ports and typed parameters, addressable from tree YAML.

    Class attributes (set by subclasses):
        NAME: the registered snake_case name used as ``type:`` in YAML.
        Params: frozen dataclass of parameters (:class:`ace_bt.stages.NoParams` by default).
        INPUT_PORTS / OUTPUT_PORTS: ``{port: PortInformation}`` (py_trees ports).
        DEFAULT_KEYS: ``{port: key}`` used when YAML does not remap the port; an absolute key
            (``/pose``) as written, a relative one under the enclosing subtree namespace.
        IS_CONDITION: True for conditions (drawn differently, never write outputs).

    Args:
        name: the node name.
        params: an instance of ``Params``; None builds the defaults (or, from XML, the
            keyword strings in ``xml_params``).
        behaviour_class_name: the tag the XML parser found (py_trees ports convention).
        **xml_params: parameter values as strings, as py_trees' XML parser passes them.
    """

    NAME: ClassVar[str] = ""
    Params: ClassVar[type] = NoParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {}
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {}
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {}
    IS_CONDITION: ClassVar[bool] = False

    def __init_subclass__(cls, **kwargs: Any) -> None:
        # Never fill py_trees' global ports registry: behaviours come only from ace-bt's
        # plugin registry (an explicit dict is passed to the XML parser).
        kwargs["register"] = False
        super().__init_subclass__(**kwargs)
        if not dataclasses.is_dataclass(cls.Params):
            raise TypeError(f"{cls.__name__}.Params must be a (frozen) dataclass")
        fields = {f.name for f in dataclasses.fields(cls.Params)}
        clash = fields & ({*cls.INPUT_PORTS, *cls.OUTPUT_PORTS, "name", "behaviour_class_name"})
        if clash:
            raise TypeError(
                f"{cls.__name__}: parameter names {sorted(clash)} clash with ports or 'name' "
                "(both are attributes in py_trees' XML format)"
            )

    def __init__(
        self,
        name: str,
        params: Any = None,
        *,
        behaviour_class_name: str | None = None,
        **kwargs: str,
    ) -> None:
        super().__init__(name=name, behaviour_class_name=behaviour_class_name or self.NAME)
        if params is None:
            params = decode_xml_params(type(self).Params, kwargs, where=name)
        elif kwargs:
            raise TypeError(f"{name}: give params or XML keyword strings, not both")
        self.params = params

    @classmethod
    def params_remap(cls, params: Any) -> dict[str, str]:
        """Ports whose key a parameter names (``set_blackboard``'s ``key``), ``{port: key}``.

        Used when the YAML does not remap the port, before ``DEFAULT_KEYS``; a relative key
        lies in the subtree namespace. Default: none.
        """
        return {}

    def read(self, port: str, default: Any = None) -> Any:
        """The value on input port ``port``, or ``default`` when it has none or holds None.

        Unlike :meth:`get_input` this never raises for missing data or a None value (the
        runner writes None for "nothing yet", e.g. ``/error``).
        """
        client = self.blackboard_client
        try:
            value = client.get(port)
        except KeyError:
            info = self.input_ports().get(port)
            return info.default_value if default is None and info is not None else default
        return default if value is None else value

    def update(self) -> py_trees.common.Status:
        """Default: SUCCESS. Subclasses override; never block."""
        return py_trees.common.Status.SUCCESS


def encode_xml_param(value: Any) -> str:
    """One parameter value as an XML attribute string (JSON; tuples become lists)."""
    return json.dumps(value, separators=(",", ":"))


def decode_xml_params(params_cls: type, strings: dict[str, str], where: str = "params") -> Any:
    """Build ``params_cls`` from XML attribute strings (JSON values, or bare strings).

    Raises:
        InputError: unknown parameter, wrong type or missing required parameter.
    """
    hints = typing.get_type_hints(params_cls) if dataclasses.is_dataclass(params_cls) else {}
    values: dict[str, Any] = {}
    for key, raw in strings.items():
        tp = hints.get(key, Any)
        try:
            decoded = json.loads(raw)
            check_type(decoded, tp)
        except (ValueError, TypeError):
            decoded = raw
        values[key] = decoded
    return build_dataclass(params_cls, values, where=f"{where}.params")
