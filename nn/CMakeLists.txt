# hsac::nn — networks composed from kernels (issue 3). Sources are listed here as they land.
add_library(hsac_nn INTERFACE)
add_library(hsac::nn ALIAS hsac_nn)
target_link_libraries(hsac_nn INTERFACE hsac::kernels)
