# hsac::dist — MPI sweeps, actors and the message benchmark over the run library (DESIGN.md §2). Built
# in every configuration so apps/ needs no #if: without HSAC_MPI, dist::World is the one-rank world
# and refuses a launch of several ranks by name.
add_library(hsac_dist STATIC
    actors.cpp
    message_bench.cpp
    sweep_mpi.cpp
    world.cpp
)
add_library(hsac::dist ALIAS hsac_dist)
target_include_directories(hsac_dist PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_dist PUBLIC hsac::run nlohmann_json::nlohmann_json PRIVATE hsac_warnings)
if(HSAC_MPI)
    target_compile_definitions(hsac_dist PRIVATE HSAC_MPI=1)
    target_link_libraries(hsac_dist PRIVATE MPI::MPI_CXX)
endif()
