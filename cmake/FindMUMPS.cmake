# FindMUMPS: the sequential double-precision MUMPS library (Debian's libmumps-seq-dev).
#
# Defines MUMPS_FOUND and the imported target MUMPS::MUMPS (dmumps_c.h, libdmumps_seq and the
# libraries it needs: mumps_common_seq, pord_seq, mpiseq_seq, whose mpi.h stub is in
# include/mumps_seq).
find_path(MUMPS_INCLUDE_DIR dmumps_c.h)
find_path(MUMPS_SEQ_INCLUDE_DIR mpi.h PATH_SUFFIXES mumps_seq)
find_library(MUMPS_DMUMPS_LIBRARY NAMES dmumps_seq)
find_library(MUMPS_COMMON_LIBRARY NAMES mumps_common_seq)
find_library(MUMPS_PORD_LIBRARY NAMES pord_seq)
find_library(MUMPS_MPISEQ_LIBRARY NAMES mpiseq_seq)

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(MUMPS
  REQUIRED_VARS MUMPS_DMUMPS_LIBRARY MUMPS_COMMON_LIBRARY MUMPS_PORD_LIBRARY MUMPS_MPISEQ_LIBRARY
                MUMPS_INCLUDE_DIR MUMPS_SEQ_INCLUDE_DIR)

if(MUMPS_FOUND AND NOT TARGET MUMPS::MUMPS)
  add_library(MUMPS::MUMPS INTERFACE IMPORTED)
  set_target_properties(MUMPS::MUMPS PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${MUMPS_INCLUDE_DIR};${MUMPS_SEQ_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES
      "${MUMPS_DMUMPS_LIBRARY};${MUMPS_COMMON_LIBRARY};${MUMPS_PORD_LIBRARY};${MUMPS_MPISEQ_LIBRARY}")
endif()
mark_as_advanced(MUMPS_INCLUDE_DIR MUMPS_SEQ_INCLUDE_DIR MUMPS_DMUMPS_LIBRARY MUMPS_COMMON_LIBRARY
                 MUMPS_PORD_LIBRARY MUMPS_MPISEQ_LIBRARY)
