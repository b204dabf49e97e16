/* The test importer's fmi2CallbackLogger. The standard's logger is C-variadic, which
 * stable Rust cannot define; calling a fixed-argument Rust function through the variadic
 * type is undefined behaviour (and wrong where varargs travel apart from named
 * arguments, as on aarch64-apple-darwin). So the variadic part is C: it formats the
 * message as an importer would and hands the text to Rust with fixed arguments. */
#include <stdarg.h>
#include <stdio.h>

void symdyn_test_record(void *env, int status, const char *category, const char *format,
                        const char *text);

void symdyn_test_logger(void *env, const char *instance, int status, const char *category,
                        const char *format, ...) {
    char text[4096];
    va_list args;
    (void)instance;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    symdyn_test_record(env, status, category, format, text);
}
