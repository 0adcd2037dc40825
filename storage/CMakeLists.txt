# sanrl::storage — the store interface (store.hpp: networks, maps, agents, Q-tables, episodes
# and runs) and its two implementations, each with the schema and its migrations: SQLite
# (sqlite_store.*, over sqlite.*) and PostgreSQL (postgres_store.*, over libpq in postgres.*).
find_package(SQLite3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
add_library(sanrl_storage sqlite.cpp store.cpp sqlite_store.cpp postgres.cpp postgres_store.cpp)
add_library(sanrl::storage ALIAS sanrl_storage)
target_link_libraries(sanrl_storage
  PUBLIC nlohmann_json::nlohmann_json sanrl_options_public
  PRIVATE SQLite::SQLite3 PkgConfig::LIBPQ sanrl_options)
