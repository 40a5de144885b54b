# The sample F´ deployment flying a spacehil run: SpacehilLink hands each Measurement to the
# JointHold law and sends its command. Built with `fprime-util generate` and `fprime-util
# build` (README.md); pass -DSPACEHIL_FSW_STATIC=ON to link the SDK statically.
cmake_minimum_required(VERSION 3.16)
cmake_policy(SET CMP0048 NEW)
project(SpacehilDeployment VERSION 1.0.0 LANGUAGES C CXX)

option(SPACEHIL_FSW_STATIC "Link the spacehil SDK statically" OFF)

include("${FPRIME_FRAMEWORK_PATH}/cmake/FPrime.cmake")
include("${FPRIME_FRAMEWORK_PATH}/cmake/FPrime-Code.cmake")

add_fprime_subdirectory("${CMAKE_CURRENT_LIST_DIR}/../Spacehil/Types/")
add_fprime_subdirectory("${CMAKE_CURRENT_LIST_DIR}/../Spacehil/SpacehilLink/")
add_fprime_subdirectory("${CMAKE_CURRENT_LIST_DIR}/../Spacehil/JointHold/")
add_fprime_subdirectory("${CMAKE_CURRENT_LIST_DIR}/Top/")

set(SOURCE_FILES "${CMAKE_CURRENT_LIST_DIR}/Main.cpp")
set(MOD_DEPS SpacehilDeployment/Top)
register_fprime_deployment()
