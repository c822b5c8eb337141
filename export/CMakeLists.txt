# export/: a policy file in other formats; ONNX through Debian's libonnx (libonnx-dev, its checker)
find_package(Protobuf REQUIRED)  # ONNX's targets link protobuf::libprotobuf
find_package(ONNX CONFIG REQUIRED)
add_library(hsac_export STATIC onnx_export.cpp)
add_library(hsac::export ALIAS hsac_export)
target_include_directories(hsac_export PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(hsac_export PUBLIC hsac::nn PRIVATE onnx onnx_proto protobuf::libprotobuf hsac_warnings)
