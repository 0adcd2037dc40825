# sanrl_embed(OUTPUT <file.cpp> HEADER <header> NAMESPACE <ns> COMMENT <text> FILES <name> <path>...)
# Adds the command that writes OUTPUT, a C++ source defining `std::span<const File> all()` in
# NAMESPACE (HEADER declares it, and `struct File { std::string_view name, data; }`): each file's
# bytes as an unsigned char array, under its name. Plain C++, so it builds with any compiler and
# assembler, and it holds no paths, so ccache caches it. It is rewritten when a file changes.
set(SANRL_EMBED_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/embed_write.cmake)

function(sanrl_embed)
  cmake_parse_arguments(PARSE_ARGV 0 arg "" "OUTPUT;HEADER;NAMESPACE;COMMENT" "FILES")
  list(LENGTH arg_FILES count)
  math(EXPR odd "${count} % 2")
  if(count EQUAL 0 OR odd)
    message(FATAL_ERROR "sanrl_embed: FILES takes pairs of a name and a path")
  endif()
  set(paths)
  math(EXPR last "${count} - 1")
  foreach(i RANGE 1 ${last} 2)
    list(GET arg_FILES ${i} path)
    list(APPEND paths ${path})
  endforeach()
  add_custom_command(
    OUTPUT ${arg_OUTPUT}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${arg_OUTPUT} -DHEADER=${arg_HEADER} -DNAMESPACE=${arg_NAMESPACE}
            -P ${SANRL_EMBED_SCRIPT} -- ${arg_FILES}
    DEPENDS ${SANRL_EMBED_SCRIPT} ${paths}
    COMMENT "${arg_COMMENT}"
    VERBATIM)
endfunction()
