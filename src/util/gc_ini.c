#include "util/gc_ini.h"

#include <string.h>

char *gc_ini_fgets(char *str, int num, gc_ini_lines *r)
{
    if (!fgets(str, num, r->f))
        return NULL;
    r->line++;
    r->indented = (str[0] == ' ' || str[0] == '\t');
    const size_t len = strlen(str);
    r->too_long = len == (size_t)num - 1 && str[len - 1] != '\n' && !feof(r->f);
    if (r->too_long) {
        int c;
        while ((c = fgetc(r->f)) != EOF && c != '\n')
            ;
    }
    return str;
}

int gc_ini_header(const char *line, char *name, size_t name_len)
{
    const char *p = line + strspn(line, " \t");
    if (*p != '[')
        return 0;
    if (p != line)
        return -1;
    const size_t len = strcspn(p + 1, "]\r\n");
    if (p[1 + len] != ']' || len >= name_len)
        return 0;
    memcpy(name, p + 1, len);
    name[len] = '\0';
    return 1;
}
