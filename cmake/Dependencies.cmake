# Every dependency comes from Debian packages (scripts/setup.sh installs them).

# glslang's exported targets use Threads::Threads without finding it themselves.
find_package(Threads REQUIRED)
find_package(Vulkan REQUIRED)
find_package(glslang CONFIG REQUIRED)
find_package(spirv_cross_c_shared CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(TinyGLTF CONFIG REQUIRED)
# glTF mesh compression: EXT_meshopt_compression and KHR_draco_mesh_compression.
find_package(meshoptimizer CONFIG REQUIRED)
find_package(draco CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)

# Debian's OpenImageIO CMake package is unusable as installed: it lists /usr/include/opencv4
# (not installed by libopenimageio-dev), the command-line tools of openimageio-tools and
# PyImath's Python module, and CMake rejects missing files of imported targets. Its
# pkg-config file names exactly the libraries we link.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)

include(${CMAKE_CURRENT_LIST_DIR}/DracoCodec.cmake)
