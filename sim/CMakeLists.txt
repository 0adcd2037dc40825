# sanrl::sim — filled by a later issue (see ARCHITECTURE.md); an INTERFACE target for now
# so the layout and the dependency arrows exist from the start.
add_library(sanrl_sim INTERFACE)
add_library(sanrl::sim ALIAS sanrl_sim)
