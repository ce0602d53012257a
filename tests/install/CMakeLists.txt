# The installed layout: programs, case files, scripts and the CMake package, used from the prefix alone.
add_test(NAME Install.PrefixIsSelfContained
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_check -P ${CMAKE_CURRENT_SOURCE_DIR}/check_install.cmake)
set_tests_properties(Install.PrefixIsSelfContained PROPERTIES TIMEOUT 600)
