# fj-drive: the drive on Linux SocketCAN (HIL/SIL executable), see fj_drive_main.c.
add_executable(fj-drive fj_drive_main.c fj_linux.c)
target_link_libraries(fj-drive PRIVATE fj_drive)
target_compile_options(fj-drive PRIVATE -Wall -Wextra -Werror -Wshadow -Wdouble-promotion)
