# The installed package, used from outside: `cmake --install` into a scratch prefix (fixture), then
# a one-file program (project/) built with find_package(magrec) and with pkg-config, and run.
# Not in the sanitizer tree: an instrumented libmagrec.a needs the sanitizer runtime in every
# program linked against it, which a plain outside project does not add.
if(MAGREC_INSTALL AND NOT MAGREC_SANITIZE)
  set(magrec_package_dir ${PROJECT_BINARY_DIR}/package-test)
  set(magrec_package_args -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${magrec_package_dir}/prefix
      -DPROJECT_DIR=${CMAKE_CURRENT_LIST_DIR}/project -DCXX=${CMAKE_CXX_COMPILER} -DGENERATOR=${CMAKE_GENERATOR})
  add_test(NAME package.install
           COMMAND ${CMAKE_COMMAND} -DSTEP=install ${magrec_package_args} -P ${CMAKE_CURRENT_LIST_DIR}/package_test.cmake)
  add_test(NAME package.find_package
           COMMAND ${CMAKE_COMMAND} -DSTEP=find_package ${magrec_package_args} -DWORK_DIR=${magrec_package_dir}/cmake
                   -P ${CMAKE_CURRENT_LIST_DIR}/package_test.cmake)
  add_test(NAME package.pkg_config
           COMMAND ${CMAKE_COMMAND} -DSTEP=pkg_config ${magrec_package_args} -DWORK_DIR=${magrec_package_dir}/pkg-config
                   -P ${CMAKE_CURRENT_LIST_DIR}/package_test.cmake)
  set_tests_properties(package.install PROPERTIES FIXTURES_SETUP magrec_installed LABELS package TIMEOUT 60)
  set_tests_properties(package.find_package package.pkg_config PROPERTIES FIXTURES_REQUIRED magrec_installed
                       LABELS package TIMEOUT 120)
endif()
