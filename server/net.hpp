#pragma once
// Namespace aliases for the server, in one small header (the Beast examples' habit).
#include <boost/asio.hpp>
#include <boost/beast.hpp>

namespace sanrl::server {
namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
}  // namespace sanrl::server
