# cmake -DSOURCE_DIR=... -DOUTPUT=... -P write_commit.cmake: writes OUTPUT, a header defining
# AFCKF_COMMIT as the source's commit as `afckf --version` reports it (short hash, "+dirty"
# with uncommitted changes to tracked files, "unknown" outside git). The file is rewritten
# only when that changes, so a build without a new commit recompiles nothing.
execute_process(COMMAND git -C "${SOURCE_DIR}" rev-parse --short HEAD
                OUTPUT_VARIABLE head OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE failed)
if(failed OR head STREQUAL "")
  set(commit unknown)
else()
  execute_process(COMMAND git -C "${SOURCE_DIR}" status --porcelain --untracked-files=no
                  OUTPUT_VARIABLE changes OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(changes STREQUAL "")
    set(commit "${head}")
  else()
    set(commit "${head}+dirty")
  endif()
endif()
set(text "#pragma once\n#define AFCKF_COMMIT \"${commit}\"\n")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
else()
  set(old "")
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
