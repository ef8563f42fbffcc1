// A minimal test runner for the native core tests: TEST(name) registers, CHECK* fail the test.
#ifndef CHECK_H
#define CHECK_H

#include <stdio.h>

struct TestCase {
  const char *name;
  void (*run)();
  TestCase *next;
};

struct TestRegistrar {
  TestRegistrar(TestCase *t);
};

extern bool test_failed;
void test_fail(const char *file, int line, const char *what);

#define TEST(name)                                               \
  static void name();                                            \
  static TestCase test_case_##name = {#name, name, 0};           \
  static TestRegistrar test_registrar_##name(&test_case_##name); \
  static void name()

#define CHECK(cond)                         \
  do {                                      \
    if (!(cond)) {                          \
      test_fail(__FILE__, __LINE__, #cond); \
      return;                               \
    }                                       \
  } while (0)

// Compares two integers and prints both when they differ.
#define CHECK_EQ(a, b)                                                         \
  do {                                                                         \
    long long check_a_ = (long long)(a), check_b_ = (long long)(b);            \
    if (check_a_ != check_b_) {                                                \
      fprintf(stderr, "  %s = %lld, %s = %lld\n", #a, check_a_, #b, check_b_); \
      test_fail(__FILE__, __LINE__, #a " == " #b);                             \
      return;                                                                  \
    }                                                                          \
  } while (0)

#endif
