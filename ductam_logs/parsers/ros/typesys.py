"""ROS message types the project reads and writes: a typestore with px4_msgs and mavros_msgs.

No rosbags store ships px4_msgs or mavros_msgs, so their ``.msg`` definitions are kept in the
package (``ductam_logs/parsers/msg/<package>/<Type>.msg``, field lines of PX4/px4_msgs and
mavros 2.12.0 without comments) and registered on top of a standard store:

* ROS 2: ``Stores.ROS2_HUMBLE`` (geometry_msgs, nav_msgs, sensor_msgs, tf2_msgs, std_msgs, ...);
* ROS 1: ``Stores.ROS1_NOETIC``.

>>> ts = typestore(2)
>>> "mavros_msgs/msg/ESCStatus" in ts.fielddefs
True

Both the bag reader and the simulator's MCAP writer use :func:`typestore`; the writer takes the
full definition text of a type (with its dependencies, ``MSG:`` sections) from :func:`msgdef_text`.
"""

from __future__ import annotations

from collections.abc import Iterable
from functools import cache
from importlib import resources
from typing import TYPE_CHECKING, Any

from ductam_logs.errors import ParseError

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

__all__ = [
    "CUSTOM_PACKAGES",
    "LazyTypestore",
    "custom_msg_texts",
    "custom_typenames",
    "msgdef_text",
    "register_msg_texts",
    "typestore",
]

#: Message packages whose definitions the project carries (``parsers/msg/<package>``).
CUSTOM_PACKAGES: tuple[str, ...] = ("px4_msgs", "mavros_msgs")


@cache
def custom_msg_texts() -> tuple[tuple[str, str], ...]:
    """``(typename, msg text)`` of every packaged definition; typename like ``px4_msgs/msg/T``.

    Read once with :mod:`importlib.resources` (so it works from a wheel or a zip too).
    """
    out: list[tuple[str, str]] = []
    root = resources.files("ductam_logs.parsers.ros").joinpath("msg")
    for package in CUSTOM_PACKAGES:
        folder = root.joinpath(package)
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.name.endswith(".msg"):
                out.append((f"{package}/msg/{entry.name[:-4]}", entry.read_text("utf-8")))
    return tuple(out)


def custom_typenames() -> tuple[str, ...]:
    """Names (``pkg/msg/Type``) of the packaged px4_msgs and mavros_msgs types."""
    return tuple(name for name, _ in custom_msg_texts())


def typestore(ros_version: int = 2) -> Typestore:
    """A fresh rosbags typestore of ``ros_version`` (1 = Noetic, 2 = Humble) with our types.

    Each call returns a new store (rosbags stores are mutable; callers may register more).

    Raises:
        ParseError: ``ros_version`` is not 1 or 2, or a packaged definition does not parse.
    """
    from rosbags.typesys import Stores, get_typestore

    if ros_version not in (1, 2):
        raise ParseError("ros_version", f"must be 1 or 2, got {ros_version!r}")
    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    store.register(dict(_custom_types()))  # type: ignore[arg-type]
    return store


class LazyTypestore:
    """:func:`typestore` of ``ros_version``, built when first used: a bag that carries its
    own message definitions (MCAP schemas, ROS 1 connection headers) is read with the
    reader's store and never needs it (building it imports the Humble/Noetic store modules and
    registers the packaged types, about 0.1-0.2 s of CPU). Hands out what the bag reader uses
    of a store: :attr:`fielddefs` (also what rosbags' ``AnyReader`` reads of its
    ``default_typestore``) and the two deserializers."""

    def __init__(self, ros_version: int) -> None:
        self._ros_version = ros_version
        self._store: Typestore | None = None

    def get(self) -> Typestore:
        """The store (built on the first call)."""
        if self._store is None:
            self._store = typestore(self._ros_version)
        return self._store

    @property
    def fielddefs(self) -> Any:
        return self.get().fielddefs

    def deserialize_cdr(self, raw: Any, typename: str) -> Any:
        return self.get().deserialize_cdr(raw, typename)

    def deserialize_ros1(self, raw: Any, typename: str) -> Any:
        return self.get().deserialize_ros1(raw, typename)


@cache
def _custom_types() -> tuple[tuple[str, object], ...]:
    """The packaged definitions parsed once (rosbags Typesdict items)."""
    from rosbags.typesys import get_types_from_msg

    types: dict[str, object] = {}
    for name, text in custom_msg_texts():
        try:
            types.update(get_types_from_msg(text, name))
        except Exception as err:  # rosbags raises its own parser errors
            raise ParseError(f"msg/{name}", f"definition does not parse: {err}") from err
    return tuple(types.items())


def register_msg_texts(store: Typestore, texts: Iterable[tuple[str, str]]) -> int:
    """Register ``(typename, full .msg text)`` pairs (e.g. MCAP ``ros2msg`` schemas) in ``store``.

    A definition that conflicts with one the store has already is skipped (the store's stays).
    Returns how many were registered.
    """
    from rosbags.typesys import get_types_from_msg

    done = 0
    for name, text in texts:
        try:
            store.register(get_types_from_msg(text, name))
        except Exception:  # conflicting or unparsable definition: keep the store's
            continue
        done += 1
    return done


def msgdef_text(typename: str, ros_version: int = 2, store: Typestore | None = None) -> str:
    """Full ``.msg`` text of ``typename`` with its dependencies (``MSG: pkg/Type`` sections).

    This is what an MCAP ``ros2msg`` schema or a ROS 1 connection header carries, e.g. for
    ``mcap_ros2.writer.Writer.register_msgdef("mavros_msgs/msg/ESCStatus", text)``.

    Raises:
        ParseError: the type is unknown to the store.
    """
    ts = store if store is not None else typestore(ros_version)
    try:
        text, _md5 = ts.generate_msgdef(typename, ros_version=ros_version)
    except Exception as err:  # rosbags TypesysError for unknown types
        raise ParseError(typename, f"unknown message type: {err}") from err
    return str(text)
