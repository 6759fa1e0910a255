stun_add_test(synth render SOURCES render_test.cpp LINKS stun_synth opencv_imgcodecs)
stun_add_test(synth synth_job SOURCES synth_job_test.cpp LINKS stun_synth stun_io stun_eval)
# The demo preset's difficulty gauge: renders the demo city (about 15 s on two
# cores) and prints the raw-pixel baseline's recall@1 on each split.
stun_add_test(synth demo_difficulty SOURCES demo_difficulty_test.cpp LINKS stun_synth)
