stun_add_test(train embed SOURCES embed_test.cpp LINKS stun_train stun_synth stun_io)
# Qt's `slots` keyword macro collides with LibTorch's IValue::slots().
target_compile_definitions(test_train_embed PRIVATE QT_NO_KEYWORDS)
add_dependencies(test_train_embed stun)
stun_add_test(train mining SOURCES mining_test.cpp LINKS stun_train)
stun_add_test(train teacher SOURCES teacher_test.cpp LINKS stun_train stun_synth stun_io)
target_compile_definitions(test_train_teacher PRIVATE QT_NO_KEYWORDS)
stun_add_test(train student SOURCES student_test.cpp LINKS stun_train stun_synth stun_io)
target_compile_definitions(test_train_student PRIVATE QT_NO_KEYWORDS)
# PyTorch interop: python3-torch builds the reference (tests/python/stun_reference.py).
stun_add_test(train interop SOURCES interop_test.cpp LINKS stun_train stun_io)
target_compile_definitions(test_train_interop PRIVATE QT_NO_KEYWORDS)
stun_add_test(train baselines SOURCES baselines_test.cpp LINKS stun_train stun_synth stun_io stun_eval)
target_compile_definitions(test_train_baselines PRIVATE QT_NO_KEYWORDS)
