cmake_minimum_required(VERSION 3.16)
project(rig_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ContactState.msg"
  "msg/ContactStates.msg"
  "msg/RigState.msg"
  "msg/BrakeCommand.msg"
  "msg/StepTiming.msg"
  "msg/FrictionCondition.msg"
  "msg/ExternalForce.msg"
  "srv/SetFriction.srv"
  "srv/ApplyForce.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
