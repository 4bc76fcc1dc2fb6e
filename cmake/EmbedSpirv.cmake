# cmake -DIN=file.spv -DOUT=file.cpp -DNAME=name -P EmbedSpirv.cmake
file(READ ${IN} hex HEX)
string(LENGTH "${hex}" nchars)
math(EXPR rem "${nchars} % 8")
if(nchars EQUAL 0 OR NOT rem EQUAL 0)
  message(FATAL_ERROR "${IN}: not a SPIR-V module (size is not a whole number of 32-bit words)")
endif()
math(EXPR nwords "${nchars} / 8")
# SPIR-V words are written little-endian by glslang: bytes b0 b1 b2 b3 -> 0xb3b2b1b0.
string(REGEX REPLACE "(..)(..)(..)(..)" "0x\\4\\3\\2\\1u," words "${hex}")
string(REGEX REPLACE "(([^,]*,){8})" "\\1\n  " words "${words}")
file(WRITE ${OUT} "// Generated from ${NAME}.comp; do not edit.\n#include <cstddef>\n#include <cstdint>\nextern const uint32_t auface_spv_${NAME}[] = {\n  ${words}\n};\nextern const size_t auface_spv_${NAME}_words = ${nwords};\n")
