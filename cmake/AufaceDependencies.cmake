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

find_program(GLSLANG_VALIDATOR glslangValidator)
if(NOT GLSLANG_VALIDATOR)
  message(FATAL_ERROR "auface: glslangValidator not found: install the Debian package 'glslang-tools'")
endif()
