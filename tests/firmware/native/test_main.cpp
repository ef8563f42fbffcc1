// Runs the native core tests: `core_tests --list`, `core_tests NAME...`, or all of them.
#include <stdio.h>
#include <string.h>

#include "check.h"

static TestCase *all_tests;
bool test_failed;

TestRegistrar::TestRegistrar(TestCase *t) {
  t->next = all_tests;
  all_tests = t;
}

void test_fail(const char *file, int line, const char *what) {
  fprintf(stderr, "  %s:%d: CHECK failed: %s\n", file, line, what);
  test_failed = true;
}

static int run(TestCase *t) {
  test_failed = false;
  t->run();
  printf("%s %s\n", test_failed ? "FAIL" : "PASS", t->name);
  return test_failed;
}

int main(int argc, char **argv) {
  if (argc == 2 && strcmp(argv[1], "--list") == 0) {
    for (TestCase *t = all_tests; t; t = t->next) printf("%s\n", t->name);
    return 0;
  }
  int failures = 0;
  if (argc == 1) {
    for (TestCase *t = all_tests; t; t = t->next) failures += run(t);
    return failures != 0;
  }
  for (int i = 1; i < argc; i++) {
    TestCase *t = all_tests;
    while (t && strcmp(t->name, argv[i]) != 0) t = t->next;
    if (!t) {
      fprintf(stderr, "no test named %s\n", argv[i]);
      return 2;
    }
    failures += run(t);
  }
  return failures != 0;
}
