cmake_minimum_required(VERSION 3.8)
project(traction_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

set(msg_files
  "msg/DriveFeedback.msg"
  "msg/TorqueCommand.msg"
  "msg/VehicleSpeed.msg"
  "msg/DriveTrainState.msg"
  "msg/DriveTrainInfo.msg"
  "msg/VirtualSensors.msg"
  "msg/ReducedModel.msg"
  "msg/ControllerStatus.msg"
  "msg/Histogram.msg"
  "msg/VehicleTraction.msg"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
