<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>simulation_interfaces</name>
  <version>1.5.1</version>
  <description>
    The subset of the ROS 2 simulator-control standard (simulation_interfaces 1.5.1, Jazzy)
    that the quarter-car node serves: Result, SimulationState, SimulatorFeatures,
    GetSimulatorFeatures, GetSimulationState, SetSimulationState, ResetSimulation,
    StepSimulation and the SimulateSteps action, with the standard's fields and constants.
    Built for the Python peer tests, since the package has no wheel on PyPI.
  </description>
  <maintainer email="quarter-car@example.invalid">quarter-car</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
