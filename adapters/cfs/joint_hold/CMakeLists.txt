# joint_hold: the sample law as a cFS application, on spacehil_link's Software Bus messages.
project(SPACEHIL_JOINT_HOLD C)

find_package(spacehil_fsw 1.0 REQUIRED)

add_cfe_app(joint_hold fsw/src/joint_hold.c)
add_cfe_app_dependency(joint_hold spacehil_link)
target_link_libraries(joint_hold spacehil_fsw::spacehil_fsw)
