# Corpus of hostile and broken inputs for the `actdesign` command (tests/test_hostile_inputs.py).
#
# Every case must be refused with exit code 2, exactly one line on stderr naming the problem, no traceback and
# nothing written (the --out folder absent or empty afterwards), in well under 10 s. Cases marked `good` are inputs
# that look suspicious but are valid and must run (exit 0).
#
# Fields of a case:
#   file     study file in this folder (omit for cases without one)
#   argv     the command line; default [run, "{study}", --out, "{out}", --no-figures]. Placeholders: {study} this
#            folder's `file`, {out} a fresh output folder that does not exist yet, {out_file} an existing regular
#            file, {here} this folder, {missing} a path that does not exist.
#   words    words the one stderr line must contain (case-insensitive)
#   key      key path the line must name, as ": <key>: " (omit when the file as a whole is at fault)
#   check    also refuse it with `actdesign check {study}` (default true when there is a file)
#   generate the file is written by the test (it would be too large to keep in the repository)
#   subprocess  also run this case through a real `actdesign` process (slower; a handful of cases)
#   good     a valid input: must exit 0
cases:
  # ---- YAML and file level ---------------------------------------------------------------------------------------
  - {file: yaml_empty.yaml, words: [empty, mapping]}
  - {file: yaml_comment_only.yaml, words: [empty]}
  - {file: yaml_not_yaml.yaml, words: [not valid yaml, line 2]}
  - {file: yaml_unclosed_flow.yaml, words: [not valid yaml, line 2]}
  - {file: yaml_truncated.yaml, words: [not valid yaml, stream end]}
  - {file: yaml_two_documents.yaml, words: [not valid yaml, another document]}
  - {file: yaml_top_level_list.yaml, words: [top level, got a list]}
  - {file: yaml_top_level_scalar.yaml, words: [top level, single value]}
  - {file: yaml_duplicate_top_key.yaml, key: evaluate, words: [duplicate key, lines 7 and 8]}
  - {file: yaml_duplicate_nested_key.yaml, key: "actuators[1].limit", words: [duplicate key]}
  - {file: yaml_alias_bomb.yaml, words: [alias], subprocess: true}
  - {file: yaml_alias_expansion.yaml, words: [expands to more than, alias]}
  - {file: yaml_recursive_alias.yaml, key: arm.self, words: [recursive alias]}
  - {file: yaml_deep_nesting.yaml, words: [nested deeper than 32]}
  - {file: yaml_deep_nesting_mappings.yaml, words: [nested deeper than 32], subprocess: true}
  - {file: yaml_python_apply_tag.yaml, key: name, subprocess: true,
     words: ["!!python/object/apply:os.system", never construct python objects]}
  - {file: yaml_python_object_new.yaml, key: name,
     words: ["!!python/object/new:subprocess.Popen", never construct python objects]}
  - {file: yaml_python_name_tag.yaml, key: name, words: ["!!python/name:os.system", refused]}
  - {file: yaml_custom_tag.yaml, key: "actuators[2].limit", words: ["!newton", not allowed]}
  - {file: yaml_binary_tag.yaml, key: name, words: ["!!binary", not allowed]}
  - {file: yaml_binary.yaml, words: [not utf-8, byte 0x89], subprocess: true}
  - {file: yaml_non_utf8.yaml, words: [not utf-8, byte 0xfc, offset 22]}
  - {file: yaml_utf16.yaml, words: [not utf-8]}
  - {file: yaml_control_char.yaml, words: [control character, U+0007]}
  - {file: yaml_over_size_cap.yaml, generate: oversize, words: [bytes, more than the limit of 1048576]}
  - {file: yaml_merge_key_misuse.yaml, words: [line 5, merge key, mapping, got scalar]}
  - {file: value_huge_integer_digits.yaml, key: seed, words: [line 2, 5000 characters, at most 100 digits]}
  # ---- values ----------------------------------------------------------------------------------------------------
  - {file: value_nan_length.yaml, key: "arm.lengths[0]", words: [finite, nan]}
  - {file: value_nan_string.yaml, key: "arm.masses[1]", words: [expected a number, "'nan'"]}
  - {file: value_inf_limit.yaml, key: "actuators[2].limit", words: [finite, inf]}
  - {file: value_negative_limit.yaml, key: "actuators[2].limit", words: [positive, "-1"]}
  - {file: value_zero_limit.yaml, key: "actuators[1].limit", words: [positive, got 0]}
  - {file: value_zero_mass.yaml, key: "arm.masses[1]", words: [positive, got 0]}
  - {file: value_negative_length.yaml, key: "arm.lengths[1]", words: [positive, "-1.0"]}
  - {file: value_crossed_box.yaml, key: "actuators[2].limit.lower", words: [lower < upper, crossed]}
  - {file: value_crossed_bounds.yaml, key: "actuators[2].limit.bounds", words: [min <= max, crossed]}
  - {file: value_limit_outside_bounds.yaml, key: "actuators[2].limit.bounds", words: [outside its bounds]}
  - {file: value_zero_coefficient.yaml, key: "actuators[2].joints.joint2", words: [non-zero coefficient]}
  - {file: value_alignment_wrong_rows.yaml, key: "designs[0].alignment", words: [expected 2 rows, got 3]}
  - {file: value_alignment_wrong_columns.yaml, key: "designs[0].alignment", words: [expected 3 columns, got 2]}
  - {file: value_alignment_ragged.yaml, key: "designs[0].alignment", words: [rows of equal length]}
  - {file: value_unactuated_joint.yaml, key: actuators, words: [no actuator spans joint joint2]}
  - {file: value_dependent_columns.yaml, key: actuators, words: [rank 1 < 2]}
  - {file: value_unknown_joint.yaml, key: "actuators[1].joints.joint9", words: [unknown joint, joint1, joint2]}
  - {file: value_unknown_actuator.yaml, key: "designs[0].actuators[1]", words: [unknown actuator, "'wrist'", shoulder]}
  - {file: value_unknown_design_limit.yaml, key: "designs[0].limits.wrist", words: [unknown actuator]}
  - {file: value_unknown_key.yaml, key: evaluation, words: [unknown key, evaluate]}
  - {file: value_wrong_type.yaml, key: arm.lengths, words: [expected a list, "'one metre'"]}
  - {file: value_bool_as_number.yaml, key: "actuators[2].limit", words: [positive number, got true]}
  - {file: value_masses_count.yaml, key: arm.masses, words: [expected 2 masses, got 3]}
  - {file: value_unknown_measure.yaml, key: evaluate.measures, words: ["'XYZ'", MFE]}
  - {file: value_ime_without_payload.yaml, key: evaluate.payload_mass, words: [payload mass]}
  - {file: value_posture_wrong_length.yaml, key: "postures[0].angles[1]", words: [expected 2 joint angles, got 1]}
  - {file: value_angle_outside_joint_limits.yaml, key: "postures[0].angles[1][1]",
     words: [170 deg, outside the limits, joint2]}
  - {file: value_unknown_joint_in_limits.yaml, key: arm.joint_limits.elbow, words: [unknown joint]}
  - {file: value_too_many_postures.yaml, key: "postures[0].axes", words: [1000000 postures, limit of 20000]}
  - {file: value_budget_unreachable.yaml, key: "optimize[0].budget", words: [cannot be met, from 0 to 6]}
  - {file: value_budget_below_fixed.yaml, key: "optimize[0].budget", words: [cannot be met, from 1 to 3]}
  - {file: value_seed_negative.yaml, key: seed, words: [integer, "-3"]}
  - {file: value_huge_number.yaml, key: "arm.lengths[0]", words: [magnitude at most, 1e+300]}
  - {file: value_huge_integer.yaml, key: "actuators[2].limit", words: [magnitude at most]}
  - {file: value_integer_key.yaml, words: [names as keys, the key 1]}
  - {file: yaml_complex_key.yaml, words: [line 8, a key must be a plain name]}
  - {file: value_grid_count_overflows.yaml, key: "postures[0].axes", subprocess: true,
     words: [18446744073709551616 postures, limit of 20000]}
  - {file: value_name_trailing_newline.yaml, key: name, words: ["'tidy\\n'", trailing]}
  - {file: value_actuator_names_differ_by_newline.yaml, key: "actuators[1].name", words: ["'shoulder\\n'", trailing]}
  - {file: value_key_escape_sequence.yaml, key: "\\x1b[2J\\x1b[31mred", words: [unknown key], subprocess: true}
  # ---- paths, names, URDFs, command line ---------------------------------------------------------------------------
  - {file: path_name_escapes.yaml, key: name, words: ["'../escape'", expected a name]}
  - {file: path_name_absolute.yaml, key: name, words: ["'/tmp/actdesign_escape'", expected a name]}
  - {file: path_name_dotdot.yaml, key: name, words: ["'..'"]}
  - {file: path_urdf_broken.yaml, key: arm.path, words: [does not parse, link_missing], subprocess: true}
  - {file: path_urdf_not_xml.yaml, key: arm.path, words: [does not parse]}
  - {file: path_urdf_missing_file.yaml, key: arm.path, words: [not found, no_such_file.urdf]}
  - {file: path_urdf_is_a_folder.yaml, key: arm.path, words: [a_folder.urdf, is a folder]}
  - {file: path_urdf_entities.yaml, key: arm.path, words: [entities.urdf, "<!ENTITY>", refused]}
  - {file: path_urdf_no_tip_frame.yaml, key: arm.tip_frame, words: ["'hand'", frames are, tip]}
  - {file: path_urdf_unknown_joint.yaml, key: "actuators[1].joints.elbow", words: [unknown joint, joint2]}
  - {file: path_urdf_angle_outside_limits.yaml, key: "postures[0].angles[0][1]", words: [200 deg, outside the limits]}
  - {id: run_out_is_a_file, file: good_study.yaml, check: false, key: "--out",
     argv: [run, "{study}", --out, "{out_file}", --no-figures], words: [not a folder], subprocess: true}
  - {id: batch_out_is_a_file, file: good_study.yaml, check: false, key: "--out",
     argv: [batch, "{study}", --out, "{out_file}", --jobs, "1"], words: [not a folder]}
  - {id: batch_zero_jobs, file: good_study.yaml, check: false, key: "--jobs",
     argv: [batch, "{study}", --out, "{out}", --jobs, "0"], words: [positive number of worker processes]}
  - {id: batch_duplicate_names, file: batch_dup_name_a.yaml, check: false, key: name,
     argv: [batch, "{study}", "{here}/batch_dup_name_b.yaml", --out, "{out}", --jobs, "1"], words: [same_name, unique]}
  - {id: batch_one_bad_file_stops_all, file: value_negative_limit.yaml, check: false,
     argv: [batch, "{here}/good_study.yaml", "{study}", --out, "{out}", --jobs, "1"], key: "actuators[2].limit",
     words: [positive]}
  - {id: study_missing, argv: [run, "{missing}", --out, "{out}"], words: [no such file]}
  - {id: study_is_a_folder, argv: [run, "{here}/urdf", --out, "{out}"], words: [is a folder]}
  - {id: check_one_bad_of_two, argv: [check, "{here}/good_study.yaml", "{here}/yaml_empty.yaml"], words: [empty]}
  - {id: unknown_option, argv: [run, "{here}/good_study.yaml", --outdir, x], words: [unrecognized arguments, --outdir]}
  - {id: no_command, argv: [], words: [required, command]}
  # ---- valid inputs that look suspicious ---------------------------------------------------------------------------
  - {file: good_urdf_missing_meshes.yaml, good: true, subprocess: true}
  - {file: good_study.yaml, good: true}
  - {file: good_yaml_merge_keys.yaml, good: true}
  # ---- sizing problems (kind: sizing) --------------------------------------------------------------------------
  - {file: sizing_infeasible.yaml, key: "optimize[0].requirements.task_sets[0]",
     words: [no candidate meets, "posture 0 (30, 60 deg)", limit_bounds, N m]}
  - {file: sizing_nan.yaml, key: "optimize[0].requirements.trajectories[0].file", words: [line 3, q2, nan, rad]}
  - {file: sizing_ragged.yaml, key: "optimize[0].requirements.trajectories[0].file", words: [line 3, 7 cells, got 5]}
  - {file: sizing_span.yaml, key: "optimize[0].candidates[1]", words: [shoulder_only, no actuator on joint joint2]}
  - {file: sizing_singular.yaml, key: "optimize[0].requirements.task_sets[0]",
     words: ["posture #1 (30, 0 deg)", singular, "m/s^2"]}
