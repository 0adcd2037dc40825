// Boost.Asio and Boost.Beast compiled once, here, instead of inline in every file that
// includes them (BOOST_ASIO_SEPARATE_COMPILATION and BOOST_BEAST_SEPARATE_COMPILATION, set for
// the whole project in CMakeLists.txt). It roughly halves the compile time of the network
// code under the sanitizers.
#include <boost/asio/impl/src.hpp>
#include <boost/beast/src.hpp>
