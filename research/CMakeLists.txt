# hsac::research — experiments of the paper that are not part of training: the distribution-matching
# toy (`hsac toy`, docs/TOY.md). It uses the training kernels and rl's RNG streams; nothing below it
# includes research/ (the layering test checks it).
add_library(hsac_research STATIC
    toy.cpp
)
add_library(hsac::research ALIAS hsac_research)
target_include_directories(hsac_research PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_research PUBLIC hsac::rl PRIVATE hsac_warnings)
