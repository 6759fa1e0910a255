stun_add_test(model losses SOURCES losses_test.cpp LINKS stun_model)
stun_add_test(model networks SOURCES networks_test.cpp LINKS stun_model)
stun_add_test(model preprocess SOURCES preprocess_test.cpp LINKS stun_model)
stun_add_test(model presets SOURCES presets_test.cpp LINKS stun_model)
# One precompiled LibTorch header for the model tests.
target_precompile_headers(test_model_losses PRIVATE <torch/torch.h>)
foreach(t networks preprocess presets)
  target_precompile_headers(test_model_${t} REUSE_FROM test_model_losses)
endforeach()
