# Spacehil_Types: the interface's messages as FPP structs and ports (SpacehilTypes.fpp) and
# their copies to and from the SDK's C structs (SpacehilConvert.hpp), both generated.
set(SOURCE_FILES
  "${CMAKE_CURRENT_LIST_DIR}/SpacehilTypes.fpp"
)
register_fprime_module()
