/* C API of the Dany fuzzy core (FCL parser and Mamdani engine), for Python ctypes tests and tools.
 *
 * Functions returning int give DANY_FUZZY_OK (0) or a negative DANY_FUZZY_E_* code. The parse
 * functions return NULL on failure and copy the message ("<source>:<line>: ...") into error. */
#ifndef DANY_FUZZY_C_H
#define DANY_FUZZY_C_H

#include <stddef.h>

#if defined(__GNUC__)
#define DANY_FUZZY_API __attribute__((visibility("default")))
#else
#define DANY_FUZZY_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define DANY_FUZZY_OK 0
#define DANY_FUZZY_E_NULL (-1)       /* a required pointer is NULL */
#define DANY_FUZZY_E_ARGUMENT (-2)   /* a count or resolution is negative */
#define DANY_FUZZY_E_INTERNAL (-3)   /* a C++ exception (e.g. out of memory) */

typedef struct dany_fuzzy dany_fuzzy;

/* An engine from FCL text (source names it in messages) or from a file. */
DANY_FUZZY_API dany_fuzzy* dany_fuzzy_parse(const char* text, const char* source, char* error, size_t error_len);
DANY_FUZZY_API dany_fuzzy* dany_fuzzy_load(const char* path, const char* source, char* error, size_t error_len);
DANY_FUZZY_API void dany_fuzzy_free(dany_fuzzy* h);

DANY_FUZZY_API int dany_fuzzy_input_count(const dany_fuzzy* h);
DANY_FUZZY_API int dany_fuzzy_output_count(const dany_fuzzy* h);

/* n evaluations: inputs is n x input_count (row-major, VAR_INPUT order), outputs n x
 * output_count. resolution 0: exact centroid; N > 0: N samples. */
DANY_FUZZY_API int dany_fuzzy_evaluate(dany_fuzzy* h, size_t n, const double* inputs, double* outputs, int resolution);

/* Checks that the system has the controller's variables (inputs e, de; output du). */
DANY_FUZZY_API int dany_fuzzy_check_controller(const dany_fuzzy* h, char* error, size_t error_len);

#ifdef __cplusplus
}
#endif

#endif
