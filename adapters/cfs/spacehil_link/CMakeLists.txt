# spacehil_link: the cFS application that joins a spacehil run (cFE's add_cfe_app). The SDK
# is found with find_package(spacehil_fsw): put its prefix in the CMAKE_PREFIX_PATH
# environment variable when building the mission (README.md).
project(SPACEHIL_LINK C)

find_package(spacehil_fsw 1.0 REQUIRED)

add_cfe_app(spacehil_link fsw/src/spacehil_link.c)
target_include_directories(spacehil_link PUBLIC fsw/inc)
target_link_libraries(spacehil_link spacehil_fsw::spacehil_fsw)
