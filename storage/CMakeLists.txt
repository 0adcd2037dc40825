# sanrl::storage — filled by a later issue (see ARCHITECTURE.md); an INTERFACE target for now
# so the layout and the dependency arrows exist from the start.
add_library(sanrl_storage INTERFACE)
add_library(sanrl::storage ALIAS sanrl_storage)
