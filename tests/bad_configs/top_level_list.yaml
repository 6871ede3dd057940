- name: bad
# expect: error: tests/bad_configs/top_level_list.yaml:1:1 the experiment file must be a mapping of fields (name, plant, controllers, ...), got list
