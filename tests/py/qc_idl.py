"""Cyclone DDS (Python `cyclonedds`) IDL of every type the quarter-car peers speak.

- quarter_car_msgs/msg: QuarterCarState, RoadProfile, SuspensionParams, ActuatorCommand, field for
  field as INTERFACE.md and msg/*.msg lay them out (CDR is positional);
- std_msgs/Header and builtin_interfaces/Time, which they contain;
- rcl_interfaces/msg types of the parameter services, and the request/response of
  SetParameters, GetParameters, GetParameterTypes, ListParameters,
  DescribeParameters and SetParametersAtomically, each twice under the same DDS
  type name: `srv.X_Request` as the .srv defines it (rmw_fastrtps's mapping: the
  request id is not in the payload) and `srv.CycloneX_Request`, which puts
  rmw_cyclonedds's 16-byte header first: `client_guid: uint64`,
  `sequence_number: int64` (see qc_peers.py for the mapping).

Every struct is final and without @xcdrv2, so it is written as XCDR1 (plain CDR,
encapsulation 00 01 00 00 little-endian), as every ROS 2 RMW writes it. DDS type
names follow the RMWs: `pkg::msg::dds_::Type_`, `pkg::srv::dds_::Type_Request_`.

This module must not use `from __future__ import annotations`: cyclonedds resolves
the field types from the class annotations.
"""

import types as _pytypes
from dataclasses import dataclass, field
from typing import Any, Callable, Dict

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import float64, int32, int64, sequence, uint8, uint16, uint32, uint64


# --- builtin_interfaces, std_msgs --------------------------------------------------------

@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


# --- quarter_car_msgs (INTERFACE.md) -----------------------------------------------------

@final
@dataclass
class QuarterCarState(IdlStruct, typename="quarter_car_msgs::msg::dds_::QuarterCarState_"):
    header: Header = field(default_factory=Header)
    step: uint64 = 0
    road_displacement: float64 = 0.0
    sprung_displacement: float64 = 0.0
    unsprung_displacement: float64 = 0.0
    sprung_velocity: float64 = 0.0
    unsprung_velocity: float64 = 0.0
    sprung_acceleration: float64 = 0.0
    unsprung_acceleration: float64 = 0.0
    suspension_travel: float64 = 0.0
    tire_deflection: float64 = 0.0


@final
@dataclass
class RoadProfile(IdlStruct, typename="quarter_car_msgs::msg::dds_::RoadProfile_"):
    header: Header = field(default_factory=Header)
    displacement: float64 = 0.0


@final
@dataclass
class ActuatorCommand(IdlStruct, typename="quarter_car_msgs::msg::dds_::ActuatorCommand_"):
    header: Header = field(default_factory=Header)
    step: uint64 = 0
    force: float64 = 0.0
    damping: float64 = 0.0


@final
@dataclass
class SuspensionParams(IdlStruct, typename="quarter_car_msgs::msg::dds_::SuspensionParams_"):
    sprung_mass: float64 = 0.0
    unsprung_mass: float64 = 0.0
    suspension_stiffness: float64 = 0.0
    suspension_damping: float64 = 0.0
    tire_stiffness: float64 = 0.0


# --- rcl_interfaces/msg ------------------------------------------------------------------

@final
@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8 = 0  # rcl_interfaces/msg/ParameterType: 0 not set, 1 bool, 2 integer, 3 double, ...
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[uint8] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@final
@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@final
@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@final
@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64 = 0.0
    to_value: float64 = 0.0
    step: float64 = 0.0


@final
@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64 = 0
    to_value: int64 = 0
    step: uint64 = 0


@final
@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: sequence[IntegerRange, 1] = field(default_factory=list)


@final
@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str] = field(default_factory=list)
    prefixes: sequence[str] = field(default_factory=list)


# --- rcl_interfaces/srv ------------------------------------------------------------------

#: service type -> (request fields, response fields), in .srv order.
SRV_FIELDS: Dict[str, Any] = {
    "SetParameters": ({"parameters": sequence[Parameter]},
                      {"results": sequence[SetParametersResult]}),
    "GetParameters": ({"names": sequence[str]},
                      {"values": sequence[ParameterValue]}),
    "GetParameterTypes": ({"names": sequence[str]},
                          {"types": sequence[uint8]}),
    "ListParameters": ({"prefixes": sequence[str], "depth": uint64},
                       {"result": ListParametersResult}),
    "DescribeParameters": ({"names": sequence[str]},
                           {"descriptors": sequence[ParameterDescriptor]}),
    "SetParametersAtomically": ({"parameters": sequence[Parameter]},
                                {"result": SetParametersResult}),
}

# --- simulation_interfaces (Jazzy 1.5.1; ros/simulation_interfaces) ----------------------

@final
@dataclass
class SimResult(IdlStruct, typename="simulation_interfaces::msg::dds_::Result_"):
    result: uint8 = 0
    error_message: str = ""


@final
@dataclass
class SimulationState(IdlStruct, typename="simulation_interfaces::msg::dds_::SimulationState_"):
    state: uint8 = 0


@final
@dataclass
class SimulatorFeatures(IdlStruct,
                        typename="simulation_interfaces::msg::dds_::SimulatorFeatures_"):
    features: sequence[uint16] = field(default_factory=list)
    spawn_formats: sequence[str] = field(default_factory=list)
    custom_info: str = ""


#: simulation_interfaces service type -> (request fields, response fields), in .srv order
#: (an empty request carries the one byte every RMW adds).
SIM_SRV_FIELDS: Dict[str, Any] = {
    "GetSimulatorFeatures": ({"structure_needs_at_least_one_member": uint8},
                             {"features": SimulatorFeatures}),
    "GetSimulationState": ({"structure_needs_at_least_one_member": uint8},
                           {"state": SimulationState, "result": SimResult}),
    "SetSimulationState": ({"state": SimulationState}, {"result": SimResult}),
    "ResetSimulation": ({"scope": uint8}, {"result": SimResult}),
    "StepSimulation": ({"steps": uint64}, {"result": SimResult}),
}

#: The rmw_cyclonedds request/reply header (serdata.hpp, cdds_request_header_t).
CYCLONE_HEADER_FIELDS: Dict[str, Any] = {"client_guid": uint64, "sequence_number": int64}


def _zero_factory(t: Any) -> Callable[[], Any]:
    """Default of an IDL field type: 0 for numbers, [] for sequences, T() for structs."""
    import typing

    if typing.get_origin(t) is typing.Annotated:
        base, *meta = typing.get_args(t)
        if any(type(m).__name__ == "sequence" for m in meta):
            return list
        return base  # int or float
    return t  # str, bool or a nested IdlStruct


def _make_struct(class_name: str, typename: str, fields_: Dict[str, Any]) -> Any:
    """A final dataclass IdlStruct named `typename`, `fields_` in order, each defaulting to zero."""

    def body(ns: Dict[str, Any]) -> None:
        ns["__annotations__"] = dict(fields_)
        ns["__module__"] = __name__
        for fname, ftype in fields_.items():
            ns[fname] = field(default_factory=_zero_factory(ftype))

    cls = _pytypes.new_class(class_name, (IdlStruct,), {"typename": typename}, body)
    globals()[class_name] = cls  # cyclonedds resolves types through the module
    return final(dataclass(cls))


srv = _pytypes.SimpleNamespace()
for _name, (_req, _rep) in SRV_FIELDS.items():
    for _kind, _fields in (("Request", _req), ("Response", _rep)):
        _typename = f"rcl_interfaces::srv::dds_::{_name}_{_kind}_"
        setattr(srv, f"{_name}_{_kind}", _make_struct(f"{_name}_{_kind}", _typename, _fields))
        setattr(srv, f"Cyclone{_name}_{_kind}",
                _make_struct(f"Cyclone{_name}_{_kind}", _typename,
                             {**CYCLONE_HEADER_FIELDS, **_fields}))
for _name, (_req, _rep) in SIM_SRV_FIELDS.items():
    for _kind, _fields in (("Request", _req), ("Response", _rep)):
        _typename = f"simulation_interfaces::srv::dds_::{_name}_{_kind}_"
        setattr(srv, f"{_name}_{_kind}", _make_struct(f"{_name}_{_kind}", _typename, _fields))
        setattr(srv, f"Cyclone{_name}_{_kind}",
                _make_struct(f"Cyclone{_name}_{_kind}", _typename,
                             {**CYCLONE_HEADER_FIELDS, **_fields}))
del _name, _req, _rep, _kind, _fields, _typename
