# SpacehilDeployment_Top: the sample deployment's topology.
set(SOURCE_FILES
  "${CMAKE_CURRENT_LIST_DIR}/instances.fpp"
  "${CMAKE_CURRENT_LIST_DIR}/topology.fpp"
  "${CMAKE_CURRENT_LIST_DIR}/SpacehilDeploymentTopology.cpp"
)
set(MOD_DEPS
  Svc/PosixTime
)
register_fprime_module()
