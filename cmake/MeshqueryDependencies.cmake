# mq_require(<Package> <debian-package> [extra find_package args...])
# find_package(<Package> CONFIG) that fails with a message naming the Debian package to install.
macro(mq_require package debian_package)
  find_package(${package} CONFIG QUIET ${ARGN})
  if(NOT ${package}_FOUND)
    message(FATAL_ERROR
      "meshquery needs ${package}: install the Debian package '${debian_package}' "
      "(apt-get install ${debian_package}, or simply run tools/run.sh deps).")
  endif()
endmacro()

# mq_optional(<Package> <debian-package> [args...]): find_package, with a notice when absent.
macro(mq_optional package debian_package)
  find_package(${package} QUIET ${ARGN})
  if(NOT ${package}_FOUND)
    message(STATUS "optional ${package} not found (Debian package '${debian_package}'): parts that need it are skipped")
  endif()
endmacro()
