cmake_minimum_required(VERSION 3.16)
project(carruthers_interfaces)

# Message definitions of the carruthers_ros node set. Generated for Python and the
# Fast DDS typesupport (and C/C++, which rosidl_generate_interfaces always builds).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
# The Replan action (goal, result, feedback) builds on action_msgs' goal status types.
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Image.msg"
  "msg/ActivityBlock.msg"
  "msg/ScheduleApproval.msg"
  "msg/Schedule.msg"
  "msg/Blackout.msg"
  "msg/BlackoutSet.msg"
  "msg/BlackoutUpdate.msg"
  "msg/BlackoutUpdateResult.msg"
  "msg/ConstraintViolation.msg"
  "msg/ValidationReport.msg"
  "msg/PlanningStatus.msg"
  "msg/ConstraintSet.msg"
  "msg/CandidateResult.msg"
  "msg/PlanningCycle.msg"
  "msg/ApprovalDecision.msg"
  "msg/SignOff.msg"
  "msg/SignOffDecision.msg"
  "msg/ReleaseStatus.msg"
  "msg/ReleasedSchedule.msg"
  "msg/OperatorRequest.msg"
  "msg/ConstraintUpdate.msg"
  "msg/ConstraintUpdateResult.msg"
  "srv/ApplyBlackoutUpdate.srv"
  "srv/ApplyConstraintUpdate.srv"
  "srv/SignSchedule.srv"
  "action/Replan.action"
  DEPENDENCIES builtin_interfaces std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
