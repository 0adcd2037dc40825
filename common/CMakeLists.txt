# sanrl::common — the little every program shares: the version (common/version.hpp, from
# version.hpp.in), UsageError and the exit codes (common/usage_error.hpp), and parse_flags
# (common/flags.hpp, header-only over Boost.ProgramOptions, which its users link).
configure_file(version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/common/version.hpp @ONLY)

add_library(sanrl_common INTERFACE)
add_library(sanrl::common ALIAS sanrl_common)
target_include_directories(sanrl_common INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/include)
target_link_libraries(sanrl_common INTERFACE sanrl_options_public)

# sanrl::asio — the compiled part of Boost.Asio and Boost.Beast (common/asio.cpp), which every
# program that includes them links.
find_package(Threads REQUIRED)
add_library(sanrl_asio STATIC asio.cpp)
add_library(sanrl::asio ALIAS sanrl_asio)
target_link_libraries(sanrl_asio PUBLIC Boost::headers Threads::Threads PRIVATE sanrl_options_public)
