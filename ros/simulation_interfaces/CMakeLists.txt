cmake_minimum_required(VERSION 3.8)
project(simulation_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# The part of the ROS 2 simulator-control standard (simulation_interfaces 1.5.1, Jazzy) that
# quarter-car serves, field for field and constant for constant as the standard has them. The
# package has no wheel on PyPI; the Python tests build it here like quarter_car_msgs.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "srv/GetSimulatorFeatures.srv"
  "srv/GetSimulationState.srv"
  "srv/SetSimulationState.srv"
  "srv/ResetSimulation.srv"
  "srv/StepSimulation.srv"
  "action/SimulateSteps.action"
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
