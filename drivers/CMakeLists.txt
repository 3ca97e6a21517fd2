# drivers: device lifecycle, CyberGlove codec and session, transports, force-device interfaces.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)

hapticd_add_module(NAME drivers
  SOURCES
    src/status.cpp
    src/profiles.cpp
    src/cyberglove_protocol.cpp
    src/force_device.cpp
    src/fd_io.cpp
    src/serial_transport.cpp
    src/tcp_transport.cpp
    src/usb_ftdi_transport.cpp
    src/transport.cpp
    src/glove_session.cpp
  DEPS hapticd::hand_model
  LIBS Threads::Threads PkgConfig::LIBUSB)

add_subdirectory(sim)
