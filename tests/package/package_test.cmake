# Steps of the package.* tests (run with `cmake -P`): install the build tree into a scratch prefix,
# then build tests/package/project/ against it with find_package or with pkg-config, and run it.
#   -DSTEP=install|find_package|pkg_config -DBUILD_DIR=<magrec build> -DPREFIX=<scratch prefix>
#   -DPROJECT_DIR=<tests/package/project> -DWORK_DIR=<scratch build dir> -DCXX=<C++ compiler>
#   -DGENERATOR=<CMake generator>
cmake_minimum_required(VERSION 3.25)

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    list(JOIN ARGN " " command)
    message(FATAL_ERROR "failed (${rc}): ${command}")
  endif()
endfunction()

if(STEP STREQUAL "install")
  file(REMOVE_RECURSE ${PREFIX})
  run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${PREFIX})
  # The installed CLI finds its data next to itself (<prefix>/bin/../share/magrec).
  run(${PREFIX}/bin/magrec field --time 2027-01-01T00:00:00Z --lat 0 --lon 0 --alt 400)
elseif(STEP STREQUAL "find_package")
  file(REMOVE_RECURSE ${WORK_DIR})
  # No build type: the quickest compile of the one-file project (the library is already optimised).
  run(${CMAKE_COMMAND} -S ${PROJECT_DIR} -B ${WORK_DIR} -G ${GENERATOR} -DCMAKE_CXX_COMPILER=${CXX}
      -DCMAKE_PREFIX_PATH=${PREFIX})
  run(${CMAKE_COMMAND} --build ${WORK_DIR})
  # The scratch prefix is not the prefix compiled into the library: the data is found through
  # $MAGREC_DATA_DIR, the documented override for a moved installation.
  run(${CMAKE_COMMAND} -E env MAGREC_DATA_DIR=${PREFIX}/share/magrec ${WORK_DIR}/magrec_consumer ${PREFIX})
elseif(STEP STREQUAL "pkg_config")
  file(REMOVE_RECURSE ${WORK_DIR})
  file(MAKE_DIRECTORY ${WORK_DIR})
  set(ENV{PKG_CONFIG_PATH} ${PREFIX}/lib/pkgconfig)
  execute_process(COMMAND pkg-config --modversion magrec OUTPUT_VARIABLE version RESULT_VARIABLE rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config does not find magrec.pc in ${PREFIX}/lib/pkgconfig")
  endif()
  message(STATUS "pkg-config: magrec ${version}")
  execute_process(COMMAND pkg-config --cflags --libs --static magrec OUTPUT_VARIABLE flags RESULT_VARIABLE rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config --cflags --libs --static magrec failed")
  endif()
  separate_arguments(flags UNIX_COMMAND "${flags}")
  run(${CXX} -std=c++20 ${PROJECT_DIR}/main.cpp -o ${WORK_DIR}/magrec_consumer ${flags})
  run(${CMAKE_COMMAND} -E env MAGREC_DATA_DIR=${PREFIX}/share/magrec ${WORK_DIR}/magrec_consumer ${PREFIX})
else()
  message(FATAL_ERROR "unknown STEP '${STEP}'")
endif()
