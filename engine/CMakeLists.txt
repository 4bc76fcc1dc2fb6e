find_package(Git QUIET)
set(AUFACE_GIT_DESCRIBE "unknown")
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --tags
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE AUFACE_GIT_DESCRIBE
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(AUFACE_GIT_DESCRIBE STREQUAL "")
    set(AUFACE_GIT_DESCRIBE "unknown")
  endif()
endif()
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.h @ONLY)

add_library(auface_engine STATIC
  tensor.cpp
  vk/loader.cpp
  vk/result.cpp
  vk/instance.cpp
  vk/device_query.cpp
  vk/context.cpp
  vk/buffer.cpp
  vk/reflect.cpp
  vk/kernel.cpp
  vk/recorder.cpp
  ops/elementwise.cpp
  ops/reduce.cpp
  ops/gemm.cpp
  ops/assemble.cpp
  ops/project.cpp
  ops/losses.cpp
  ops/normals.cpp
  ops/shade.cpp
  ops/raster.cpp
  io/image.cpp
  io/codec.cpp
  io/video.cpp
  io/landmarks.cpp
  io/safetensors.cpp
  io/atomic_file.cpp
  io/csv.cpp
  io/output_folder.cpp
  render/face_renderer.cpp
  render/face_params.cpp
  render/coefficients.cpp
  au/prior.cpp
  au/detect.cpp
  au/labels.cpp
  frontend/detect.cpp
  frontend/predictor_io.cpp
  frontend/align.cpp
  frontend/skin.cpp
  frontend/draw.cpp
  frontend/prepare.cpp
  ops/au_losses.cpp
  ops/deformation.cpp
  nn/conv.cpp
  nn/norm.cpp
  nn/elementwise.cpp
  nn/pool.cpp
  nn/linear.cpp
  nn/optim.cpp
  nn/resnet.cpp
  nn/checkpoint.cpp
  nn/train_step.cpp
  model/face_model.cpp
  model/contour.cpp
  model/h5.cpp
  model/obj.cpp
  model/mesh.cpp
  model/au_model.cpp
  model/ict_import.cpp
  model/bfm_import.cpp
  model/test_model.cpp
  model/device_model.cpp
)
auface_embed_shaders(auface_engine ${PROJECT_SOURCE_DIR}/shaders)

# dlib's HOG face detector, decoded at build time and embedded uncompressed
# (frontend/hog_export.cpp): deserialised in milliseconds at run time.
add_executable(auface_hog_export frontend/hog_export.cpp)
target_link_libraries(auface_hog_export PRIVATE auface_warnings auface_dlib)
set(AUFACE_HOG_CPP ${CMAKE_CURRENT_BINARY_DIR}/generated/hog_detector.cpp)
add_custom_command(
  OUTPUT ${AUFACE_HOG_CPP}
  COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=0 $<TARGET_FILE:auface_hog_export> ${AUFACE_HOG_CPP}
  DEPENDS auface_hog_export
  COMMENT "embed dlib's frontal face detector"
  VERBATIM)
target_sources(auface_engine PRIVATE ${AUFACE_HOG_CPP})
target_include_directories(auface_engine PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated
                           PRIVATE ${PROJECT_SOURCE_DIR}/shaders)  # kernel_limits.h
target_link_libraries(auface_engine PUBLIC nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS}
                      PRIVATE auface_warnings auface_hdf5 Eigen3::Eigen auface_dlib)

# OpenImageIO and FFmpeg in their own module, loaded at run time (io/codec.h): their ~260
# shared libraries are not loaded before main() of every program.
add_library(auface_codec MODULE io/codec_oiio.cpp io/codec_av.cpp)
target_include_directories(auface_codec PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(auface_codec PRIVATE auface_warnings auface_oiio PkgConfig::AUFACE_AV)
add_dependencies(auface_engine auface_codec)
target_compile_definitions(auface_engine PRIVATE AUFACE_CODEC_MODULE_PATH="$<TARGET_FILE:auface_codec>")

# Scoring (auface eval): NoW / BU-3DFE geometry protocols. Its own library so that only the
# programs that score link Open3D (ICP, PLY) and Coin3D (VRML97 scans).
add_library(auface_eval STATIC eval/mesh_io.cpp eval/surface.cpp eval/geometry.cpp)
target_include_directories(auface_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(auface_eval PUBLIC auface_engine PRIVATE auface_warnings auface_open3d auface_coin Eigen3::Eigen)
