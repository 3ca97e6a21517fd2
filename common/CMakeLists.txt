# common: the bottom module. Text and file helpers every module's set-up code shares: the strict
# INI reader and writer, trim, the one number parser (from_chars: no hex floats, no locale),
# bounded whole-file reads, the owned file descriptor (UniqueFd). No device, hand, scene or
# daemon notion may live here.
hapticd_add_module(NAME common
  SOURCES
    src/text.cpp
    src/ini.cpp
    src/unique_fd.cpp)
