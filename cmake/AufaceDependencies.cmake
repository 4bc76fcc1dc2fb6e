# Finds the build-time dependencies. Each one names the Debian package that provides it,
# so a missing dependency fails the configure step with the fix.
#
# The Vulkan loader is NOT linked: engine/vk/loader.cpp opens libvulkan.so.1 at run time,
# so a machine without Vulkan gets a clear error message instead of a dynamic-linker failure.

function(auface_require_header header package)
  find_path(_auface_found_${package} ${header})
  if(NOT _auface_found_${package})
    message(FATAL_ERROR "auface: header <${header}> not found: install the Debian package '${package}' (apt-get install ${package})")
  endif()
endfunction()

auface_require_header(vulkan/vulkan.h libvulkan-dev)
find_package(Threads REQUIRED)

find_package(CLI11 CONFIG QUIET)
if(NOT CLI11_FOUND)
  auface_require_header(CLI/CLI.hpp libcli11-dev)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
endif()

find_package(nlohmann_json 3.10 CONFIG QUIET)
if(NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "auface: nlohmann_json not found: install the Debian package 'nlohmann-json3-dev'")
endif()

# yaml-cpp: the training configs (trainer/train/config.h).
find_package(yaml-cpp CONFIG QUIET)
if(NOT yaml-cpp_FOUND)
  message(FATAL_ERROR "auface: yaml-cpp not found: install the Debian package 'libyaml-cpp-dev'")
endif()

# GLM: small-vector math of the CPU references and host geometry (dvec3, dmat3), so a
# reference reads like its shader. Header-only.
auface_require_header(glm/glm.hpp libglm-dev)

find_program(GLSLANG_VALIDATOR glslangValidator)
if(NOT GLSLANG_VALIDATOR)
  message(FATAL_ERROR "auface: glslangValidator not found: install the Debian package 'glslang-tools'")
endif()

find_package(HDF5 COMPONENTS C)
if(NOT HDF5_FOUND)
  message(FATAL_ERROR "auface: HDF5 not found: install the Debian package 'libhdf5-dev'")
endif()
add_library(auface_hdf5 INTERFACE)
target_include_directories(auface_hdf5 SYSTEM INTERFACE ${HDF5_INCLUDE_DIRS})
target_link_libraries(auface_hdf5 INTERFACE ${HDF5_C_LIBRARIES})
target_compile_definitions(auface_hdf5 INTERFACE ${HDF5_DEFINITIONS})

find_package(Eigen3 3.3 CONFIG QUIET)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "auface: Eigen not found: install the Debian package 'libeigen3-dev'")
endif()

# OpenImageIO: Debian's CMake config also demands the command-line tools (another package),
# so the library and header are found directly.
find_path(AUFACE_OIIO_INCLUDE OpenImageIO/imageio.h)
find_library(AUFACE_OIIO_LIB OpenImageIO)
find_library(AUFACE_OIIO_UTIL_LIB OpenImageIO_Util)
if(NOT AUFACE_OIIO_INCLUDE OR NOT AUFACE_OIIO_LIB OR NOT AUFACE_OIIO_UTIL_LIB)
  message(FATAL_ERROR "auface: OpenImageIO not found: install the Debian package 'libopenimageio-dev'")
endif()
add_library(auface_oiio INTERFACE)
target_include_directories(auface_oiio SYSTEM INTERFACE ${AUFACE_OIIO_INCLUDE})
target_link_libraries(auface_oiio INTERFACE ${AUFACE_OIIO_LIB} ${AUFACE_OIIO_UTIL_LIB})

# FFmpeg's libraries: videos, decoded in order by the codec module (io/codec_av.cpp).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(AUFACE_AV QUIET IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
endif()
if(NOT AUFACE_AV_FOUND)
  message(FATAL_ERROR "auface: FFmpeg's libraries not found: install the Debian packages 'pkg-config', "
                      "'libavformat-dev', 'libavcodec-dev', 'libswscale-dev' and 'libavutil-dev'")
endif()

# dlib: face detection (HOG) and the 68-point shape predictor of the photo front end. The
# predictor's trained model comes from libdlib-data at run time (frontend/detect.h).
find_path(AUFACE_DLIB_INCLUDE dlib/image_processing/frontal_face_detector.h)
find_library(AUFACE_DLIB_LIB dlib)
# Debian's dlib is built with BLAS and LAPACK, which its header templates call directly.
find_library(AUFACE_BLAS_LIB blas)
find_library(AUFACE_LAPACK_LIB lapack)
if(NOT AUFACE_DLIB_INCLUDE OR NOT AUFACE_DLIB_LIB OR NOT AUFACE_BLAS_LIB OR NOT AUFACE_LAPACK_LIB)
  message(FATAL_ERROR "auface: dlib not found: install the Debian packages 'libdlib-dev' and 'libdlib-data'")
endif()
add_library(auface_dlib INTERFACE)
target_include_directories(auface_dlib SYSTEM INTERFACE ${AUFACE_DLIB_INCLUDE})
target_link_libraries(auface_dlib INTERFACE ${AUFACE_DLIB_LIB} ${AUFACE_LAPACK_LIB} ${AUFACE_BLAS_LIB})

# Open3D: ICP (point-to-plane) and PLY reading for `auface eval geometry`. Its headers are
# included as system headers (they do not build cleanly with our warnings).
find_package(Open3D CONFIG QUIET)
if(NOT Open3D_FOUND)
  message(FATAL_ERROR "auface: Open3D not found: install the Debian package 'libopen3d-dev'")
endif()
add_library(auface_open3d INTERFACE)
get_target_property(AUFACE_OPEN3D_INCLUDES Open3D::Open3D INTERFACE_INCLUDE_DIRECTORIES)
target_include_directories(auface_open3d SYSTEM INTERFACE ${AUFACE_OPEN3D_INCLUDES})
target_link_libraries(auface_open3d INTERFACE Open3D::Open3D)

# Coin3D: reads VRML97 (.wrl), the format of BU-3DFE's scans.
find_package(Coin CONFIG QUIET)
if(NOT Coin_FOUND)
  message(FATAL_ERROR "auface: Coin3D not found: install the Debian package 'libcoin-dev'")
endif()
add_library(auface_coin INTERFACE)
get_target_property(AUFACE_COIN_INCLUDES Coin::Coin INTERFACE_INCLUDE_DIRECTORIES)
if(AUFACE_COIN_INCLUDES)
  target_include_directories(auface_coin SYSTEM INTERFACE ${AUFACE_COIN_INCLUDES})
endif()
target_link_libraries(auface_coin INTERFACE Coin::Coin)
