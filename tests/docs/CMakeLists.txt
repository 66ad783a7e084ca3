# Documentation references stay inside the repository: every docs/ path named in a tracked file
# exists, cited sections (docs/method.md §N) exist, and nothing points at notes outside the
# repository. `ctest -L docs`; what is checked: tests/docs/check_doc_refs.py --help.
add_test(NAME docs_refs COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_doc_refs.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs_refs PROPERTIES LABELS docs)
# The folders as layers: no include runs against the order stated in docs/style.md "Layout".
add_test(NAME layers COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_layers.py ${PROJECT_SOURCE_DIR})
set_tests_properties(layers PROPERTIES LABELS docs)
