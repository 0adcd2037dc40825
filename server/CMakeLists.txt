# sanrl::server — filled by a later issue (see ARCHITECTURE.md); an INTERFACE target for now
# so the layout and the dependency arrows exist from the start.
add_library(sanrl_server INTERFACE)
add_library(sanrl::server ALIAS sanrl_server)
