# Spacehil_JointHold: the sample deployment's joint-hold law.
set(SOURCE_FILES
  "${CMAKE_CURRENT_LIST_DIR}/JointHold.fpp"
  "${CMAKE_CURRENT_LIST_DIR}/JointHold.cpp"
)
set(MOD_DEPS
  Spacehil/Types
)
register_fprime_module()
