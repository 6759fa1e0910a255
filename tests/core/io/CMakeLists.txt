stun_add_test(io npy SOURCES npy_test.cpp LINKS stun_io)
stun_add_test(io structure_file SOURCES structure_file_test.cpp LINKS stun_io)
stun_add_test(io folder_layout SOURCES folder_layout_test.cpp LINKS stun_io)
stun_add_test(io run_file SOURCES run_file_test.cpp LINKS stun_io HDF5::HDF5)
