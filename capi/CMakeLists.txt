# The C API (include/hsac/): shared libraries a game links without hsac's C++ types, oneTBB or JSON.
#   hsac::policy  libhsac_policy: load a policy file and act (include/hsac/policy.h); nn/ and kernels/ only
#   hsac::env     libhsac_env: the registered envs from C (include/hsac/env.h), for game loops and tests
# The static layers inside are linked privately and their symbols hidden (--exclude-libs), so only
# the hsac_* functions are exported; they are compiled position-independent for that.
set_target_properties(hsac_kernels hsac_nn hsac_envs PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(hsac_policy SHARED policy.cpp)
add_library(hsac::policy ALIAS hsac_policy)
target_link_libraries(hsac_policy PRIVATE hsac::nn hsac_warnings)

add_library(hsac_env SHARED env.cpp)
add_library(hsac::env ALIAS hsac_env)
target_link_libraries(hsac_env PRIVATE hsac::envs hsac_warnings)

foreach(lib hsac_policy hsac_env)
    string(REPLACE "hsac_" "" export_name ${lib})
    target_include_directories(${lib} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                             $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
    target_include_directories(${lib} PRIVATE ${PROJECT_SOURCE_DIR})
    set_target_properties(${lib} PROPERTIES EXPORT_NAME ${export_name} VERSION ${PROJECT_VERSION} SOVERSION 0
                          CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
    target_compile_definitions(${lib} PRIVATE HSAC_BUILDING)
    target_link_options(${lib} PRIVATE -Wl,--exclude-libs,ALL)
    if(NOT HSAC_SANITIZE)
        target_link_options(${lib} PRIVATE -Wl,--no-undefined)
    endif()
endforeach()

install(TARGETS hsac_policy hsac_env EXPORT hsacTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/hsac DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT hsacTargets NAMESPACE hsac:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hsac)
include(CMakePackageConfigHelpers)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/hsacConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/hsacConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hsac)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/hsacConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hsacConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/hsacConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hsac)
file(RELATIVE_PATH HSAC_PC_UP /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)  # relocatable .pc
configure_file(${PROJECT_SOURCE_DIR}/cmake/hsac.pc.in ${CMAKE_CURRENT_BINARY_DIR}/hsac.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/hsac.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
# the CPU check runs before anything built for the kernels' instruction sets: baseline x86-64 code
target_sources(hsac_policy PRIVATE cpu_check.cpp)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set_source_files_properties(cpu_check.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64;-mtune=generic")
endif()
