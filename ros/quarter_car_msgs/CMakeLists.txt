cmake_minimum_required(VERSION 3.8)
project(quarter_car_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# msg/ is a symlink to the repository's msg/ folder, the only copy of the
# message definitions (INTERFACE.md fixes their fields).
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ActuatorCommand.msg"
  "msg/QuarterCarState.msg"
  "msg/RoadProfile.msg"
  "msg/SuspensionParams.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
