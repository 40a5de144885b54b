# Spacehil_SpacehilLink: the link to a spacehil run, over the flight-software SDK
# (find_package(spacehil_fsw): CMAKE_PREFIX_PATH names where scripts/install_sdk.sh put it).
find_package(spacehil_fsw 1.0 REQUIRED)
set(SOURCE_FILES
  "${CMAKE_CURRENT_LIST_DIR}/SpacehilLink.fpp"
  "${CMAKE_CURRENT_LIST_DIR}/SpacehilLink.cpp"
)
set(MOD_DEPS
  Spacehil/Types
)
register_fprime_module()
if (SPACEHIL_FSW_STATIC)
  target_link_libraries("${FPRIME_CURRENT_MODULE}" PUBLIC spacehil_fsw::static)
else()
  target_link_libraries("${FPRIME_CURRENT_MODULE}" PUBLIC spacehil_fsw::spacehil_fsw)
endif()
