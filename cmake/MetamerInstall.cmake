# Install rules, the CMake package (find_package(Metamer CONFIG) → Metamer::pipeline,
# Metamer::plugins), metamer.pc and the Debian packages (cpack -G DEB). docs/install.md says
# what goes where and why.
#
# The library is static, so a consumer links what it links privately too: the package config
# finds every one of those dependencies (cmake/MetamerConfig.cmake.in), metamer.pc requires
# them. The plugins (mesh readers, shaders) are an OBJECT library: their registration objects
# must be linked whole, which an archive would not guarantee, so they are installed as object
# files and come with the CMake package only.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(METAMER_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Metamer)

set_target_properties(metamer_pipeline PROPERTIES OUTPUT_NAME metamer EXPORT_NAME pipeline)
set_target_properties(metamer_plugins PROPERTIES EXPORT_NAME plugins)

install(TARGETS metamer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/man/ DESTINATION ${CMAKE_INSTALL_MANDIR}/man1
        COMPONENT runtime FILES_MATCHING PATTERN "*.1")
# Printer descriptions for --printer (the J750 is also built in; the J5 is only here).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/printers/ DESTINATION ${CMAKE_INSTALL_DATADIR}/metamer/printers
        COMPONENT runtime FILES_MATCHING PATTERN "*.json")

# metamer_warnings goes along only because the two link it privately: a static library's
# private links are exported as link-only items, so it adds no compile options to consumers.
set_target_properties(metamer_warnings PROPERTIES EXPORT_NAME build_warnings)
install(TARGETS metamer_pipeline metamer_plugins metamer_warnings EXPORT MetamerTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
        OBJECTS DESTINATION ${CMAKE_INSTALL_LIBDIR}/metamer/plugins COMPONENT dev
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/pipeline/include/metamer
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
install(FILES ${PROJECT_BINARY_DIR}/pipeline/include/metamer/core/Version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/metamer/core COMPONENT dev)
install(EXPORT MetamerTargets NAMESPACE Metamer:: DESTINATION ${METAMER_CMAKE_DIR}
        COMPONENT dev)

# Dependencies the library may or may not link, depending on the tree (fmt: message formatting).
set(METAMER_FIND_OPTIONAL "")
set(METAMER_PC_OPTIONAL "")
set(METAMER_DEV_OPTIONAL "")
if(TARGET fmt::fmt)
    string(APPEND METAMER_FIND_OPTIONAL "find_dependency(fmt CONFIG)\n")
    string(APPEND METAMER_PC_OPTIONAL " fmt")
    string(APPEND METAMER_DEV_OPTIONAL ", libfmt-dev")
endif()

# The folder of OpenVDB's Find module, which Debian keeps off CMake's module path.
set(METAMER_OPENVDB_MODULE_DIR "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB")
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/MetamerConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/MetamerConfig.cmake
                              INSTALL_DESTINATION ${METAMER_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/MetamerConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/MetamerConfig.cmake
              ${PROJECT_BINARY_DIR}/MetamerConfigVersion.cmake
        DESTINATION ${METAMER_CMAKE_DIR} COMPONENT dev)

# pkg-config: relocatable (${pcfiledir}), so `cmake --install --prefix P` needs no reconfigure.
file(RELATIVE_PATH METAMER_PC_TO_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" METAMER_PC_TO_PREFIX "${METAMER_PC_TO_PREFIX}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/metamer.pc.in ${PROJECT_BINARY_DIR}/metamer.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/metamer.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT dev)

# Debian packages: metamer (the command, its manual pages, the printer descriptions; Depends
# from dpkg-shlibdeps on the linked shared libraries) and metamer-dev (headers, library, CMake
# package, metamer.pc; Depends on Debian 12's -dev packages the consumer links against).
set(CPACK_PACKAGE_NAME metamer)
set(CPACK_PACKAGE_VENDOR "Metamer")
set(CPACK_PACKAGE_CONTACT "Metamer developers <metamer@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "RGBA meshes to voxel material arrangements for PolyJet printers (GrabCAD Voxel Print)")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_GENERATOR DEB)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME metamer)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_DEV_PACKAGE_NAME metamer-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "libopenvdb-dev, libtbb-dev, libglm-dev, nlohmann-json3-dev, libimath-dev, libopenmesh-dev, \
libopenimageio-dev, liblcms2-dev, libzip-dev, libminizip-dev, zlib1g-dev, nettle-dev, \
libexpat1-dev, pkg-config${METAMER_DEV_OPTIONAL}")
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "the metamer command, its manual pages and printer descriptions")
set(CPACK_COMPONENT_DEV_DESCRIPTION "the metamer::pipeline library, its headers, CMake package and metamer.pc")
include(CPack)
