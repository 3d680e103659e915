# The text formats shared by axyb-solve, axybd and the tools: pose files (CSV/JSON), robot
# model INI, calibration JSON. Like libaxyb it never touches the file system.
add_library(axyb_formats STATIC
  src/common.c
  src/poses.c
  src/model.c
  src/calibration.c)
# The kinematic calibration's JSON (issue 14).
target_sources(axyb_formats PRIVATE src/kinematics_json.c)
# Timestamped tracker/joint CSVs and the "time_offset" JSON block (issue 13).
target_sources(axyb_formats PRIVATE src/streams.c)
target_include_directories(axyb_formats
                           PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Installed, the static library's users link -ljansson -linih themselves (no pkg-config lookup
# in axybConfig.cmake); the shared one keeps them private.
target_link_libraries(axyb_formats PUBLIC axyb
                      PRIVATE $<BUILD_INTERFACE:PkgConfig::JANSSON> $<BUILD_INTERFACE:PkgConfig::INIH> m
                      INTERFACE $<INSTALL_INTERFACE:jansson> $<INSTALL_INTERFACE:inih>)
# Robot models from every source (built-in, INI, URDF through urdfdom) and the model writers;
# installed static users link urdfdom's model library, tinyxml and console_bridge themselves.
target_sources(axyb_formats PRIVATE src/model_io.c src/urdf.cpp)
pkg_check_modules(URDFDOM IMPORTED_TARGET urdfdom tinyxml console_bridge)
axyb_require(VARS URDFDOM_FOUND
             MESSAGE "axyb_formats reads URDF robot models with urdfdom (Debian liburdfdom-dev)")
target_link_libraries(axyb_formats PRIVATE $<BUILD_INTERFACE:PkgConfig::URDFDOM>
                      INTERFACE $<INSTALL_INTERFACE:urdfdom_model> $<INSTALL_INTERFACE:tinyxml>
                                $<INSTALL_INTERFACE:console_bridge>)
set_target_properties(axyb_formats PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_definitions(axyb_formats PRIVATE _DEFAULT_SOURCE) # M_PI
if(AXYB_BUILD_SHARED)
  axyb_add_shared(axyb_formats axyb_formats_shared PUBLIC axyb_shared
                  PRIVATE PkgConfig::JANSSON PkgConfig::INIH PkgConfig::URDFDOM m)
endif()
