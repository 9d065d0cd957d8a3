# Installs the build tree into WORK/prefix, builds the consumer against it
# (with compiler CXX and compile and link flags FLAGS) and checks what it
# prints. Run by ctest (install_consumer).
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed")
endif()
foreach(f bin/shbake lib/libshbake-oiio.so lib/libshbake-render.so share/man/man1/shbake.1 share/man/man1/shbake-project.1 include/shbake/core/sh.h share/shbake/ocio/config.ocio)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE}/tests/consumer -B ${WORK}/build -G Ninja
                        -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_CXX_COMPILER=${CXX} "-DCMAKE_CXX_FLAGS=${FLAGS}"
                        "-DCMAKE_EXE_LINKER_FLAGS=${FLAGS}" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer configure failed")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK}/build RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer build failed")
endif()
execute_process(COMMAND ${WORK}/build/consumer OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(rc OR NOT out MATCHES "^shbake [0-9.]+ 0.785398 0.282095")
  message(FATAL_ERROR "consumer printed '${out}'")
endif()
execute_process(COMMAND ${WORK}/prefix/bin/shbake --version OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(rc OR NOT out MATCHES "^shbake ")
  message(FATAL_ERROR "installed shbake --version printed '${out}'")
endif()
# The installed binary finds its plugins (beside the installed libshbake):
# JPEG is written through libshbake-oiio.so, evaluate renders through
# libshbake-render.so.
execute_process(COMMAND ${WORK}/prefix/bin/shbake -q irradiance ${SOURCE}/samples/sky.exr --size 16x8 -o ${WORK}/irradiance.jpg
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc OR NOT EXISTS ${WORK}/irradiance.jpg)
  message(FATAL_ERROR "installed shbake could not write JPEG through its OpenImageIO plugin: ${err}")
endif()
execute_process(COMMAND ${WORK}/prefix/bin/shbake -q evaluate ${SOURCE}/samples/suzanne-draco.glb --light ${SOURCE}/samples/sky.exr
                        --size 32x32 -o ${WORK}/render.exr
                RESULT_VARIABLE rc ERROR_VARIABLE err)
if(rc OR NOT EXISTS ${WORK}/render.exr)
  message(FATAL_ERROR "installed shbake could not render through its renderer plugin: ${err}")
endif()
