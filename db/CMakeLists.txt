# regolith_db: the SQLite results store and the job claim protocol.
add_library(regolith_db STATIC
  sqlite.cpp
  store.cpp
  cluster.cpp
  query.cpp
)
target_include_directories(regolith_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(regolith_db PUBLIC SQLite::SQLite3)
