# dofc security init: CA, identities, governance and permissions for DDS Security (OpenSSL).
add_library(dofc_security security_command.cc security_documents.cc security_init.cc)
add_library(dofc::security ALIAS dofc_security)
target_include_directories(dofc_security PUBLIC ${PROJECT_SOURCE_DIR}/nodes)
target_link_libraries(dofc_security PUBLIC dofc::model CLI11::CLI11
                      PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
dofc_target_defaults(dofc_security)
