stun_add_test(torchio torch_file SOURCES torch_file_test.cpp LINKS stun_torchio LABELS readers)
