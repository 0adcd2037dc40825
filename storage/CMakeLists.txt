# sanrl::storage — the store interface (store.hpp: networks, maps, agents, Q-tables, episodes
# and runs) and its SQLite implementation (sqlite_store.*: the schema and its migrations).
find_package(SQLite3 REQUIRED)
add_library(sanrl_storage sqlite.cpp store.cpp sqlite_store.cpp)
add_library(sanrl::storage ALIAS sanrl_storage)
target_link_libraries(sanrl_storage
  PUBLIC nlohmann_json::nlohmann_json sanrl_options_public
  PRIVATE SQLite::SQLite3 sanrl_options)
