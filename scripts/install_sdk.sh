#!/usr/bin/env bash
# Builds spacehil's flight-software SDK and installs it under PREFIX:
#   PREFIX/include/{spacehil.h,spacehil_fsw.h,spacehil_fsw.hpp}
#   PREFIX/lib/libspacehil_fsw.{so,a}
#   PREFIX/lib/pkgconfig/spacehil_fsw.pc            (pkg-config --cflags --libs spacehil_fsw)
#   PREFIX/lib/cmake/spacehil_fsw/spacehil_fswConfig.cmake   (find_package(spacehil_fsw))
# Usage: scripts/install_sdk.sh PREFIX [--debug] [--no-build]
#   --debug: a debug build (faster to make); --no-build: install what target/ holds.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 1 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
  echo "usage: scripts/install_sdk.sh PREFIX [--debug] [--no-build]" >&2
  exit 2
fi
prefix=$1
shift
profile=release
build=yes
for a in "$@"; do
  case "$a" in
    --debug) profile=debug ;;
    --no-build) build=no ;;
    *) echo "install_sdk.sh: unknown option $a (expected --debug or --no-build)" >&2; exit 2 ;;
  esac
done
# Built together with the spacehil package: the same features of the shared crates as
# the README's `cargo build --release`, so an already built checkout compiles the SDK alone
# (built on its own, cargo would compile about 60 crates again with other features).
if [ $build = yes ]; then
  if [ $profile = release ]; then
    cargo build --release -p spacehil -p spacehil-fsw
  else
    cargo build -p spacehil -p spacehil-fsw
  fi
fi
for f in "target/$profile/libspacehil_fsw.so" "target/$profile/libspacehil_fsw.a"; do
  if [ ! -f "$f" ]; then
    echo "install_sdk.sh: $f is missing: build it (drop --no-build)" >&2
    exit 1
  fi
done
version=$(sed -n 's/^version = "\(.*\)"/\1/p' fsw/Cargo.toml | head -1)
mkdir -p "$prefix/include" "$prefix/lib/pkgconfig" "$prefix/lib/cmake/spacehil_fsw"
prefix=$(cd "$prefix" && pwd)
install -m 644 interface/include/spacehil.h fsw/include/spacehil_fsw.h fsw/include/spacehil_fsw.hpp "$prefix/include/"
install -m 755 "target/$profile/libspacehil_fsw.so" "$prefix/lib/"
install -m 644 "target/$profile/libspacehil_fsw.a" "$prefix/lib/"
# What the static library needs from the system (rustc --print native-static-libs).
static_libs="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"
# The prefix relative to the .pc file itself: the SDK may be moved or copied as a folder.
cat > "$prefix/lib/pkgconfig/spacehil_fsw.pc" <<PC
prefix=\${pcfiledir}/../..
libdir=\${prefix}/lib
includedir=\${prefix}/include

Name: spacehil_fsw
Description: spacehil flight-software SDK: join a spacehil run as its flight software
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -Wl,-rpath,\${libdir} -lspacehil_fsw
Libs.private: $static_libs
PC
cat > "$prefix/lib/cmake/spacehil_fsw/spacehil_fswConfig.cmake" <<CM
# spacehil flight-software SDK $version: find_package(spacehil_fsw) gives the targets
# spacehil_fsw::spacehil_fsw (shared) and spacehil_fsw::static.
get_filename_component(_spacehil_fsw_prefix "\${CMAKE_CURRENT_LIST_DIR}/../../.." ABSOLUTE)
if(NOT TARGET spacehil_fsw::spacehil_fsw)
  add_library(spacehil_fsw::spacehil_fsw SHARED IMPORTED)
  set_target_properties(spacehil_fsw::spacehil_fsw PROPERTIES
    IMPORTED_LOCATION "\${_spacehil_fsw_prefix}/lib/libspacehil_fsw.so"
    INTERFACE_INCLUDE_DIRECTORIES "\${_spacehil_fsw_prefix}/include")
  add_library(spacehil_fsw::static STATIC IMPORTED)
  set_target_properties(spacehil_fsw::static PROPERTIES
    IMPORTED_LOCATION "\${_spacehil_fsw_prefix}/lib/libspacehil_fsw.a"
    INTERFACE_INCLUDE_DIRECTORIES "\${_spacehil_fsw_prefix}/include"
    INTERFACE_LINK_LIBRARIES "util;rt;pthread;m;dl")
endif()
set(spacehil_fsw_VERSION $version)
CM
cat > "$prefix/lib/cmake/spacehil_fsw/spacehil_fswConfigVersion.cmake" <<CM
set(PACKAGE_VERSION $version)
if(PACKAGE_FIND_VERSION VERSION_GREATER PACKAGE_VERSION)
  set(PACKAGE_VERSION_COMPATIBLE FALSE)
else()
  string(REGEX MATCH "^[0-9]+" _major "\${PACKAGE_FIND_VERSION}")
  string(REGEX MATCH "^[0-9]+" _have "\${PACKAGE_VERSION}")
  if(_major STREQUAL _have)
    set(PACKAGE_VERSION_COMPATIBLE TRUE)
  else()
    set(PACKAGE_VERSION_COMPATIBLE FALSE)
  endif()
endif()
CM
echo "installed the spacehil flight-software SDK $version ($profile) in $prefix"
