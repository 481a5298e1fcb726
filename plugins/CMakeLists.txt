# Built-in plugins: one folder per implementation under plugins/<kind>/<name>/, each registering
# itself by name with the registry (core/Registry.h). An OBJECT library, so every registration
# object is linked into whatever uses the plugins.
file(GLOB plugin_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*/*.cc)
add_library(metamer_plugins OBJECT ${plugin_sources})
add_library(metamer::plugins ALIAS metamer_plugins)
target_link_libraries(metamer_plugins PUBLIC metamer::pipeline PRIVATE metamer_warnings)
# The 3MF reader reads zip packages (libzip) and their XML (expat); the VRML reader inflates
# .wrl.gz / .wrz (zlib).
find_package(EXPAT REQUIRED)
target_link_libraries(metamer_plugins PRIVATE EXPAT::EXPAT PkgConfig::LIBZIP ZLIB::ZLIB)
