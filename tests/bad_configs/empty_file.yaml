
# expect: error: tests/bad_configs/empty_file.yaml:1:1 the experiment file is empty
