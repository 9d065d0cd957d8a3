# Start-up (issue 14): what the shbake binary loads before it runs a command.
# OpenImageIO (~260 libraries), EGL/OpenGL and OpenVDB are plugins loaded when a
# command needs them (lib/src/core/plugin.h); neither may reach the binary's
# start-up closure again, through libshbake or anything else. Run by ctest
# (startup_links) with BIN, the shbake binary, and PLUGINS, the plugin files.
execute_process(COMMAND ldd ${BIN} OUTPUT_VARIABLE closure RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "ldd ${BIN} failed")
endif()
foreach(heavy libOpenImageIO libEGL libGL libGLX libgdal libopencv libavcodec libopenvdb libblosc)
  if(closure MATCHES "${heavy}[.-]")
    message(FATAL_ERROR "${BIN} loads ${heavy} at start-up:\n${closure}")
  endif()
endforeach()
foreach(plugin ${PLUGINS})
  if(NOT EXISTS ${plugin})
    message(FATAL_ERROR "plugin not built: ${plugin}")
  endif()
endforeach()
string(REGEX MATCHALL "\n" lines "${closure}")
list(LENGTH lines count)
message(STATUS "${BIN}: ${count} libraries at start-up")
