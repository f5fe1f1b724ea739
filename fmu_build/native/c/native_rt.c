/* Message text as Python formats it: repr of a float (the shortest digits that read back to the
   same double, laid out as CPython's float_repr_style 'short'), of an integer, of a bool. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "native_rt.h"

void rt_text_init(RtText *t) {
    t->n = 0;
    t->text[0] = '\0';
}

void rt_text_str(RtText *t, const char *s) {
    while (*s != '\0' && t->n + 1 < sizeof t->text) t->text[t->n++] = *s++;
    t->text[t->n] = '\0';
}

/* the shortest digits of |x| (x finite, not 0) and the decimal exponent: x = 0.DIGITS * 10^decpt */
static void shortest(double x, char *digits, int *decpt) {
    char buffer[40];
    int p;
    for (p = 1; p <= 17; p++) {
        snprintf(buffer, sizeof buffer, "%.*e", p - 1, x);
        if (strtod(buffer, NULL) == x) break;
    }
    {
        /* buffer: D[.DDD]e[+-]XX */
        char *e = strchr(buffer, 'e');
        int n = 0;
        const char *c;
        for (c = buffer; c < e; c++)
            if (*c >= '0' && *c <= '9') digits[n++] = *c;
        while (n > 1 && digits[n - 1] == '0') n--;
        digits[n] = '\0';
        *decpt = atoi(e + 1) + 1;
    }
}

void rt_text_repr(RtText *t, double x) {
    char digits[40], out[64];
    int decpt, n, k = 0, i;
    if (isnan(x)) {
        rt_text_str(t, "nan");
        return;
    }
    if (isinf(x)) {
        rt_text_str(t, x > 0 ? "inf" : "-inf");
        return;
    }
    if (x == 0.0) {
        rt_text_str(t, signbit(x) ? "-0.0" : "0.0");
        return;
    }
    if (x < 0) out[k++] = '-';
    shortest(fabs(x), digits, &decpt);
    n = (int)strlen(digits);
    if (decpt <= -4 || decpt > 16) {
        out[k++] = digits[0];
        if (n > 1) {
            out[k++] = '.';
            for (i = 1; i < n; i++) out[k++] = digits[i];
        }
        k += snprintf(out + k, sizeof out - (size_t)k, "e%c%02d", decpt - 1 < 0 ? '-' : '+', abs(decpt - 1));
    } else if (decpt <= 0) {
        out[k++] = '0';
        out[k++] = '.';
        for (i = 0; i < -decpt; i++) out[k++] = '0';
        for (i = 0; i < n; i++) out[k++] = digits[i];
    } else if (decpt >= n) {
        for (i = 0; i < n; i++) out[k++] = digits[i];
        for (i = n; i < decpt; i++) out[k++] = '0';
        out[k++] = '.';
        out[k++] = '0';
    } else {
        for (i = 0; i < n; i++) {
            if (i == decpt) out[k++] = '.';
            out[k++] = digits[i];
        }
    }
    out[k] = '\0';
    rt_text_str(t, out);
}

void rt_text_int(RtText *t, double x) {
    char out[400];
    snprintf(out, sizeof out, "%.0f", x);  /* exact for an integral double */
    rt_text_str(t, out);
}

void rt_text_bool(RtText *t, double x) { rt_text_str(t, x != 0.0 ? "True" : "False"); }

/* Python's format(x, ".<precision>g") (f"{x:.6g}"): C's %.*g but for nan ("nan", whatever its sign) */
void rt_text_g(RtText *t, double x, int precision) {
    char out[64];
    if (isnan(x)) {
        rt_text_str(t, "nan");
        return;
    }
    snprintf(out, sizeof out, "%.*g", precision, x);
    rt_text_str(t, out);
}

/* A message in one call: `template` with a value after each marker \001K (K: 'r' repr, 'i' int, 'b' bool,
   'g' then one digit: format(x, ".<digit>g")); \001\001 is \001 itself.  The values are doubles. */
void rt_text_format(RtText *t, const char *template, ...) {
    va_list values;
    const char *p = template;
    char one[2] = {0, 0};
    rt_text_init(t);
    va_start(values, template);
    while (*p != '\0') {
        if (*p != '\001') {
            one[0] = *p++;
            rt_text_str(t, one);
            continue;
        }
        switch (p[1]) {
        case 'r': rt_text_repr(t, va_arg(values, double)); p += 2; break;
        case 'i': rt_text_int(t, va_arg(values, double)); p += 2; break;
        case 'b': rt_text_bool(t, va_arg(values, double)); p += 2; break;
        case 'g':
            if (p[2] >= '0' && p[2] <= '9') {
                rt_text_g(t, va_arg(values, double), p[2] - '0');
                p += 3;
                break;
            }
            p += 2;
            break;
        case '\001': rt_text_str(t, "\001"); p += 2; break;
        default: p += p[1] != '\0' ? 2 : 1; break;
        }
    }
    va_end(values);
}

/* ---- primitives: what has a data-dependent loop, the Python's operations in its order ---- */

/* fmu_common/linalg.py's jacobi_eigenvalues: in = the n x n matrix by rows, tiny, max_sweeps; out = the
   eigenvalues in ascending order (a stable insertion sort: sorted()'s order, the inputs being finite),
   then 1.0 if a sweep rotated nothing, else 0.0.  The matrix is rotated in place (in is scratch). */
void rt_jacobi_eigenvalues(int n_in, double *in, double *out) {
    int n = 0, p, q, r, i, j, sweep, rotated, converged = 0;
    double tiny, *m = in;
    double max_sweeps;
    while ((n + 1) * (n + 1) + 2 <= n_in) n++;
    tiny = in[n * n];
    max_sweeps = in[n * n + 1];
#define M(i, j) m[(i) * n + (j)]
    for (sweep = 0; sweep < max_sweeps; sweep++) {
        rotated = 0;
        for (p = 0; p < n - 1; p++) {
            for (q = p + 1; q < n; q++) {
                double apq = M(p, q), app, aqq, theta, t, c, s, tau;
                if (apq == 0.0) continue;
                app = M(p, p);
                aqq = M(q, q);
                if (fabs(apq) <= 1e-17 * sqrt(fabs(app * aqq)) || fabs(apq) <= tiny) {
                    M(p, q) = M(q, p) = 0.0;
                    continue;
                }
                rotated = 1;
                theta = (aqq - app) / (2.0 * apq);
                t = 1.0 / (fabs(theta) + sqrt(theta * theta + 1.0));
                if (theta < 0.0) t = -t;
                c = 1.0 / sqrt(t * t + 1.0);
                s = t * c;
                tau = s / (1.0 + c);
                M(p, p) = app - t * apq;
                M(q, q) = aqq + t * apq;
                M(p, q) = M(q, p) = 0.0;
                for (r = 0; r < n; r++) {
                    if (r != p && r != q) {
                        double arp = M(r, p), arq = M(r, q);
                        M(r, p) = M(p, r) = arp - s * (arq + tau * arp);
                        M(r, q) = M(q, r) = arq + s * (arp - tau * arq);
                    }
                }
            }
        }
        if (!rotated) {
            converged = 1;
            break;
        }
    }
    for (i = 0; i < n; i++) {
        double x = M(i, i);
        for (j = i; j > 0 && x < out[j - 1]; j--) out[j] = out[j - 1];
        out[j] = x;
    }
#undef M
    out[n] = converged ? 1.0 : 0.0;
}

/* ---- resources/start_values.json: FmuSlave._apply_start_values ------------------------------
   A JSON reader written once: json.loads's grammar (with NaN, Infinity, -Infinity) and its error
   messages ("Expecting value: line 1 column 9 (char 8)"), and the Python repr of a value for
   _set_start's messages. */
#include <errno.h>
#include <limits.h>

#include "native_model.h"

typedef struct {
    const char *s;
    size_t n, pos;
    RtText *error;   /* the message, once one is found */
    int failed;
} Json;

enum { J_NONE, J_BOOL, J_INT, J_FLOAT, J_STR, J_LIST, J_DICT };

typedef struct {
    int type;
    double number;   /* J_BOOL, J_INT, J_FLOAT */
    int int_fits;    /* J_INT: within int */
    long integer;
    RtText repr;     /* Python's repr of the value */
} JsonValue;

static int ws(char ch) { return ch == ' ' || ch == '\t' || ch == '\n' || ch == '\r'; }

static size_t skip(const Json *j, size_t pos) {
    while (pos < j->n && ws(j->s[pos])) pos++;
    return pos;
}

/* JSONDecodeError's text: msg, line, column, char (characters, not bytes) */
static void json_error(Json *j, const char *msg, size_t pos) {
    size_t k, chars = 0, line = 1, column_start = 0;
    char tail[96];
    if (j->failed) return;
    for (k = 0; k < pos && k < j->n; k++) {
        unsigned char ch = (unsigned char)j->s[k];
        if ((ch & 0xC0) == 0x80) continue;
        chars++;
        if (ch == '\n') {
            line++;
            column_start = chars;
        }
    }
    j->failed = 1;
    rt_text_init(j->error);
    rt_text_str(j->error, msg);
    snprintf(tail, sizeof tail, ": line %lu column %lu (char %lu)", (unsigned long)line,
             (unsigned long)(chars - column_start + 1), (unsigned long)chars);
    rt_text_str(j->error, tail);
}

/* a str's repr as Python writes it ('...' unless it holds ' and no ") */
static void repr_string(RtText *t, const char *s, size_t n) {
    size_t k;
    int single = 0, dbl = 0;
    char quote, buffer[8];
    for (k = 0; k < n; k++) {
        single |= s[k] == '\'';
        dbl |= s[k] == '"';
    }
    quote = single && !dbl ? '"' : '\'';
    buffer[0] = quote;
    buffer[1] = '\0';
    rt_text_str(t, buffer);
    for (k = 0; k < n; k++) {
        unsigned char ch = (unsigned char)s[k];
        if (ch == (unsigned char)quote || ch == '\\') snprintf(buffer, sizeof buffer, "\\%c", ch);
        else if (ch == '\n') snprintf(buffer, sizeof buffer, "\\n");
        else if (ch == '\r') snprintf(buffer, sizeof buffer, "\\r");
        else if (ch == '\t') snprintf(buffer, sizeof buffer, "\\t");
        else if (ch < 0x20 || ch == 0x7f) snprintf(buffer, sizeof buffer, "\\x%02x", ch);
        else snprintf(buffer, sizeof buffer, "%c", ch);
        rt_text_str(t, buffer);
    }
    buffer[0] = quote;
    buffer[1] = '\0';
    rt_text_str(t, buffer);
}

static void put_utf8(char *out, size_t *n, unsigned long code) {
    if (code < 0x80) out[(*n)++] = (char)code;
    else if (code < 0x800) {
        out[(*n)++] = (char)(0xC0 | (code >> 6));
        out[(*n)++] = (char)(0x80 | (code & 0x3F));
    } else if (code < 0x10000) {
        out[(*n)++] = (char)(0xE0 | (code >> 12));
        out[(*n)++] = (char)(0x80 | ((code >> 6) & 0x3F));
        out[(*n)++] = (char)(0x80 | (code & 0x3F));
    } else {
        out[(*n)++] = (char)(0xF0 | (code >> 18));
        out[(*n)++] = (char)(0x80 | ((code >> 12) & 0x3F));
        out[(*n)++] = (char)(0x80 | ((code >> 6) & 0x3F));
        out[(*n)++] = (char)(0x80 | (code & 0x3F));
    }
}

static int hex4(const Json *j, size_t pos, unsigned long *code) {
    size_t k;
    *code = 0;
    if (pos + 4 > j->n) return 0;
    for (k = pos; k < pos + 4; k++) {
        char ch = j->s[k];
        int d = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10
              : ch >= 'A' && ch <= 'F' ? ch - 'A' + 10 : -1;
        if (d < 0) return 0;
        *code = *code * 16 + (unsigned long)d;
    }
    return 1;
}

/* json.decoder.py_scanstring from pos (after the opening quote): the decoded UTF-8 in out (of n_out
   bytes, at most the input's length + 1), the position after the closing quote */
static size_t scan_string(Json *j, size_t pos, char *out, size_t *n_out) {
    size_t begin = pos - 1;
    *n_out = 0;
    for (;;) {
        unsigned char ch;
        if (pos >= j->n) {
            json_error(j, "Unterminated string starting at", begin);
            return pos;
        }
        ch = (unsigned char)j->s[pos];
        if (ch == '"') return pos + 1;
        if (ch < 0x20) {
            json_error(j, "Invalid control character at", pos);   /* the messages of json's C scanner */
            return pos;
        }
        if (ch != '\\') {
            out[(*n_out)++] = (char)ch;
            pos++;
            continue;
        }
        pos++;
        if (pos >= j->n) {
            json_error(j, "Unterminated string starting at", begin);
            return pos;
        }
        ch = (unsigned char)j->s[pos];
        if (ch == 'u') {
            unsigned long code, low;
            if (!hex4(j, pos + 1, &code)) {
                json_error(j, "Invalid \\uXXXX escape", pos);   /* json's position: the u's */
                return pos;
            }
            pos += 5;
            if (code >= 0xD800 && code <= 0xDBFF && pos + 1 < j->n && j->s[pos] == '\\' && j->s[pos + 1] == 'u') {
                if (!hex4(j, pos + 2, &low)) {
                    json_error(j, "Invalid \\uXXXX escape", pos + 1);
                    return pos;
                }
                if (low >= 0xDC00 && low <= 0xDFFF) {
                    code = 0x10000 + (((code - 0xD800) << 10) | (low - 0xDC00));
                    pos += 6;
                }
            }
            put_utf8(out, n_out, code);
            continue;
        }
        {
            const char *from = "\"\\/bfnrt", *to = "\"\\/\b\f\n\r\t";
            const char *found = ch ? strchr(from, (char)ch) : NULL;
            if (found == NULL) {
                json_error(j, "Invalid \\escape", pos - 1);
                return pos;
            }
            out[(*n_out)++] = to[found - from];
            pos++;
        }
    }
}

static size_t scan_value(Json *j, size_t pos, JsonValue *v);

/* the number at pos (json's NUMBER_RE), or 0 if there is none */
static size_t scan_number(Json *j, size_t pos, JsonValue *v) {
    size_t k = pos, int_end;
    int is_float = 0;
    char buffer[512];
    if (k < j->n && j->s[k] == '-') k++;
    if (k < j->n && j->s[k] == '0') k++;
    else if (k < j->n && j->s[k] >= '1' && j->s[k] <= '9')
        while (k < j->n && j->s[k] >= '0' && j->s[k] <= '9') k++;
    else return 0;
    int_end = k;
    if (k + 1 < j->n && j->s[k] == '.' && j->s[k + 1] >= '0' && j->s[k + 1] <= '9') {
        k += 2;
        while (k < j->n && j->s[k] >= '0' && j->s[k] <= '9') k++;
        is_float = 1;
    }
    if (k < j->n && (j->s[k] == 'e' || j->s[k] == 'E')) {
        size_t e = k + 1;
        if (e < j->n && (j->s[e] == '+' || j->s[e] == '-')) e++;
        if (e < j->n && j->s[e] >= '0' && j->s[e] <= '9') {
            while (e < j->n && j->s[e] >= '0' && j->s[e] <= '9') e++;
            k = e;
            is_float = 1;
        }
    }
    (void)int_end;
    if (k - pos >= sizeof buffer) {
        json_error(j, "a number too long for this reader", pos);
        return k;
    }
    memcpy(buffer, j->s + pos, k - pos);
    buffer[k - pos] = '\0';
    v->number = strtod(buffer, NULL);   /* correctly rounded, as float() and int.__float__ */
    rt_text_init(&v->repr);
    if (is_float) {
        v->type = J_FLOAT;
        rt_text_repr(&v->repr, v->number);
    } else {
        v->type = J_INT;
        errno = 0;
        v->integer = strtol(buffer, NULL, 10);
        v->int_fits = errno == 0 && v->integer >= INT_MIN && v->integer <= INT_MAX;
        rt_text_str(&v->repr, strcmp(buffer, "-0") == 0 ? "0" : buffer);
    }
    return k;
}

static int starts(const Json *j, size_t pos, const char *word) {
    size_t n = strlen(word);
    return pos + n <= j->n && memcmp(j->s + pos, word, n) == 0;
}

/* a list or dict: its repr; for the top-level object, each (key, value) to apply */
static size_t scan_container(Json *j, size_t pos, JsonValue *v, int dict,
                             void (*each)(void *, const char *, size_t, JsonValue *), void *context) {
    char close = dict ? '}' : ']';
    int first = 1;
    rt_text_init(&v->repr);
    rt_text_str(&v->repr, dict ? "{" : "[");
    v->type = dict ? J_DICT : J_LIST;
    pos = skip(j, pos);
    if (pos < j->n && j->s[pos] == close) {
        rt_text_str(&v->repr, dict ? "}" : "]");
        return pos + 1;
    }
    for (;;) {
        JsonValue *item = malloc(sizeof *item);
        char *key = NULL;
        size_t n_key = 0;
        if (item == NULL) {
            json_error(j, "out of memory", pos);
            return pos;
        }
        if (dict) {
            if (pos >= j->n || j->s[pos] != '"') {
                json_error(j, "Expecting property name enclosed in double quotes", pos);
                free(item);
                return pos;
            }
            key = malloc(j->n - pos + 1);
            if (key == NULL) {
                free(item);
                json_error(j, "out of memory", pos);
                return pos;
            }
            pos = scan_string(j, pos + 1, key, &n_key);
            key[n_key] = '\0';
            pos = skip(j, pos);
            if (!j->failed && (pos >= j->n || j->s[pos] != ':')) json_error(j, "Expecting ':' delimiter", pos);
            pos = skip(j, pos + 1);
        }
        if (!j->failed) pos = scan_value(j, pos, item);
        if (!j->failed) {
            if (!first) rt_text_str(&v->repr, ", ");
            if (dict) {
                repr_string(&v->repr, key, n_key);
                rt_text_str(&v->repr, ": ");
            }
            rt_text_str(&v->repr, item->repr.text);
            if (each != NULL) each(context, key, n_key, item);
        }
        free(key);
        free(item);
        if (j->failed) return pos;
        first = 0;
        pos = skip(j, pos);
        if (pos < j->n && j->s[pos] == close) {
            rt_text_str(&v->repr, dict ? "}" : "]");
            return pos + 1;
        }
        if (pos >= j->n || j->s[pos] != ',') {
            json_error(j, "Expecting ',' delimiter", pos);
            return pos;
        }
        pos = skip(j, pos + 1);
    }
}

/* json's scan_once at pos (no whitespace before it) */
static size_t scan_value(Json *j, size_t pos, JsonValue *v) {
    size_t end;
    rt_text_init(&v->repr);
    if (pos < j->n && j->s[pos] == '"') {
        char *text = malloc(j->n - pos + 1);
        size_t n = 0;
        if (text == NULL) {
            json_error(j, "out of memory", pos);
            return pos;
        }
        end = scan_string(j, pos + 1, text, &n);
        v->type = J_STR;
        repr_string(&v->repr, text, n);
        free(text);
        return end;
    }
    if (pos < j->n && (j->s[pos] == '{' || j->s[pos] == '['))
        return scan_container(j, pos + 1, v, j->s[pos] == '{', NULL, NULL);
    if (starts(j, pos, "null")) { v->type = J_NONE; rt_text_str(&v->repr, "None"); return pos + 4; }
    if (starts(j, pos, "true")) { v->type = J_BOOL; v->number = 1.0; rt_text_str(&v->repr, "True"); return pos + 4; }
    if (starts(j, pos, "false")) { v->type = J_BOOL; v->number = 0.0; rt_text_str(&v->repr, "False"); return pos + 5; }
    end = scan_number(j, pos, v);
    if (end) return end;
    if (starts(j, pos, "NaN")) { v->type = J_FLOAT; v->number = NAN; rt_text_str(&v->repr, "nan"); return pos + 3; }
    if (starts(j, pos, "Infinity")) { v->type = J_FLOAT; v->number = HUGE_VAL; rt_text_str(&v->repr, "inf"); return pos + 8; }
    if (starts(j, pos, "-Infinity")) { v->type = J_FLOAT; v->number = -HUGE_VAL; rt_text_str(&v->repr, "-inf"); return pos + 9; }
    json_error(j, "Expecting value", pos);
    return pos;
}

typedef struct {
    NativeInstance *m;
    const NativeModel *model;
    Json *j;
    RtText *error;
    int failed;
    size_t n, capacity;   /* the pairs of the object, in order */
    char **keys;
    size_t *key_sizes;
    JsonValue *values;
} Apply;

static void collect(void *context, const char *key, size_t n_key, JsonValue *v) {
    Apply *a = context;
    if (a->n == a->capacity) {
        size_t n = a->capacity ? 2 * a->capacity : 8;
        char **keys = realloc(a->keys, n * sizeof *keys);
        size_t *sizes = keys ? realloc(a->key_sizes, n * sizeof *sizes) : NULL;
        JsonValue *values = sizes ? realloc(a->values, n * sizeof *values) : NULL;
        if (keys) a->keys = keys;
        if (sizes) a->key_sizes = sizes;
        if (values == NULL) {
            json_error(a->j, "out of memory", 0);
            return;
        }
        a->values = values;
        a->capacity = n;
    }
    a->keys[a->n] = malloc(n_key + 1);
    if (a->keys[a->n] == NULL) {
        json_error(a->j, "out of memory", 0);
        return;
    }
    memcpy(a->keys[a->n], key, n_key + 1);
    a->key_sizes[a->n] = n_key;
    a->values[a->n++] = *v;
}

static int same_key(const Apply *a, size_t x, size_t y) {
    return a->key_sizes[x] == a->key_sizes[y] && memcmp(a->keys[x], a->keys[y], a->key_sizes[x]) == 0;
}

/* FmuSlave._set_start: the first problem stops (the values before it stay set) */
static void apply_one(void *context, const char *name, size_t n_name, JsonValue *v) {
    Apply *a = context;
    const NativeVariable *found = NULL;
    unsigned k;
    char type_name[16];
    if (a->failed) return;
    for (k = 0; k < a->model->n_variables; k++)
        if (strlen(a->model->variables[k].name) == n_name && memcmp(a->model->variables[k].name, name, n_name) == 0)
            found = &a->model->variables[k];
    rt_text_init(a->error);
    if (found == NULL || (found->causality != 'p' && found->causality != 'i')) {
        repr_string(a->error, name, n_name);
        rt_text_str(a->error, " is not a parameter or an input of ");
        rt_text_str(a->error, a->model->model_name);
        a->failed = 1;
        return;
    }
    snprintf(type_name, sizeof type_name, "%s", found->type == 'R' ? "Real" : found->type == 'I' ? "Integer" : "Boolean");
    if ((v->type == J_BOOL) != (found->type == 'B') ||
        !(v->type == J_BOOL || v->type == J_INT || (v->type == J_FLOAT && found->type == 'R'))) {
        rt_text_str(a->error, found->name);
        rt_text_str(a->error, " = ");
        rt_text_str(a->error, v->repr.text);
        rt_text_str(a->error, " is not a ");
        rt_text_str(a->error, type_name);
        rt_text_str(a->error, " value");
        a->failed = 1;
        return;
    }
    if (found->type == 'R') {
        if (v->type == J_INT && isinf(v->number)) {
            rt_text_str(a->error, "int too large to convert to float");
            a->failed = 1;
            return;
        }
        a->m->r[found->vr] = v->number;
    } else if (found->type == 'I') {
        if (!v->int_fits) {
            rt_text_str(a->error, found->name);
            rt_text_str(a->error, " = ");
            rt_text_str(a->error, v->repr.text);
            rt_text_str(a->error, " does not fit an FMI Integer (32 bits) in a native FMU");
            a->failed = 1;
            return;
        }
        a->m->i[found->vr] = (int)v->integer;
    } else {
        a->m->b[found->vr] = v->number != 0.0;
    }
}

/* the resources folder of an FMI 2 resource location URI (file:///dir, file:/dir, file://localhost/dir),
   or of an FMI 3 resource path (a plain directory path); NULL if it is neither */
static char *uri_path(const char *uri) {
    const char *p;
    char *path, *out;
    if (uri == NULL || uri[0] == '\0') return NULL;
    if (strncmp(uri, "file:", 5) != 0) {
        if (strstr(uri, "://") != NULL) return NULL;   /* another scheme: not a local folder */
        path = malloc(strlen(uri) + 1);
        if (path != NULL) strcpy(path, uri);
        return path;
    }
    p = uri + 5;
    if (strncmp(p, "///", 3) == 0) p += 2;
    else if (strncmp(p, "//localhost/", 12) == 0) p += 11;
    else if (strncmp(p, "//", 2) == 0) return NULL;
    path = malloc(strlen(p) + 1);
    if (path == NULL) return NULL;
    for (out = path; *p; p++) {
        unsigned long code;
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], '\0'};
            code = strtoul(hex, NULL, 16);
            *out++ = (char)code;
            p += 2;
        } else {
            *out++ = *p;
        }
    }
    *out = '\0';
#ifdef _WIN32
    if (path[0] == '/' && path[1] && path[2] == ':') memmove(path, path + 1, strlen(path));
#endif
    return path;
}

int rt_start_values(NativeInstance *m, const NativeModel *model, const char *resource_location, RtText *error) {
    char *folder = uri_path(resource_location), *file_name, *text;
    FILE *file;
    long size;
    Json j;
    JsonValue top;
    Apply a;
    size_t end, k;
    if (folder == NULL) return 0;
    file_name = malloc(strlen(folder) + 32);
    if (file_name == NULL) {
        free(folder);
        return 0;
    }
    sprintf(file_name, "%s%s%s", folder, folder[0] && folder[strlen(folder) - 1] == '/' ? "" : "/", "start_values.json");
    free(folder);
    file = fopen(file_name, "rb");
    free(file_name);
    if (file == NULL) return 0;   /* no file: the compiled start values */
    rt_text_init(error);
    rt_text_str(error, "fmi2Instantiate: cannot use resources/start_values.json: ");
    if (fseek(file, 0, SEEK_END) != 0 || (size = ftell(file)) < 0 || fseek(file, 0, SEEK_SET) != 0 ||
        (text = malloc((size_t)size + 1)) == NULL) {
        fclose(file);
        rt_text_str(error, "it cannot be read");
        return 1;
    }
    if (fread(text, 1, (size_t)size, file) != (size_t)size) {
        fclose(file);
        free(text);
        rt_text_str(error, "it cannot be read");
        return 1;
    }
    fclose(file);
    text[size] = '\0';
    {
        RtText message;
        j.s = text;
        j.n = (size_t)size;
        j.error = &message;
        j.failed = 0;
        a.m = m;
        a.model = model;
        a.j = &j;
        a.error = &message;
        a.failed = 0;
        a.n = a.capacity = 0;
        a.keys = NULL;
        a.key_sizes = NULL;
        a.values = NULL;
        if (j.n >= 3 && memcmp(text, "\357\273\277", 3) == 0) {
            json_error(&j, "Unexpected UTF-8 BOM (decode using utf-8-sig)", 0);
        } else {
            end = skip(&j, 0);
            if (end < j.n && text[end] == '{') {
                /* json.load reads the whole document before FmuSlave applies it: check it first */
                end = scan_container(&j, end + 1, &top, 1, NULL, NULL);
                if (!j.failed && skip(&j, end) != j.n) json_error(&j, "Extra data", skip(&j, end));
                if (!j.failed) scan_container(&j, skip(&j, 0) + 1, &top, 1, collect, &a);
                /* a dict: a repeated key keeps its first place and takes its last value */
                for (k = 0; !j.failed && k < a.n; k++) {
                    size_t earlier, last = k;
                    for (earlier = 0; earlier < k && !same_key(&a, earlier, k); earlier++) {
                    }
                    if (earlier < k) continue;
                    for (earlier = k + 1; earlier < a.n; earlier++)
                        if (same_key(&a, earlier, k)) last = earlier;
                    apply_one(&a, a.keys[k], a.key_sizes[k], &a.values[last]);
                }
            } else {
                end = scan_value(&j, end, &top);
                if (!j.failed && skip(&j, end) != j.n) json_error(&j, "Extra data", skip(&j, end));
                if (!j.failed) {
                    rt_text_init(&message);
                    rt_text_str(&message, "it must hold one JSON object, {variable: value}");
                    a.failed = 1;
                }
            }
        }
        free(text);
        for (k = 0; k < a.n; k++) free(a.keys[k]);
        free(a.keys);
        free(a.key_sizes);
        free(a.values);
        if (!j.failed && !a.failed) return 0;
        rt_text_str(error, message.text);
        return 1;
    }
}
