/* The documentation keeps up with the code: every parameter key of every component table is
 * listed in docs/file-formats.md with its unit, so the reference cannot silently drift. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atdrive/atdrive.h"
#include "test_util.h"

int main(void)
{
    char *doc = atd_test_read_text(ATD_SOURCE_DIR "/docs/file-formats.md");
    ATD_CHECK(doc != NULL);
    if (doc == NULL) {
        ATD_TEST_END();
    }
    const atd_param_table *tables[] = {atd_converter_param_table(), atd_lockup_param_table(),
                                       atd_engine_param_table(), atd_gearbox_param_table(),
                                       atd_vehicle_param_table(), atd_driver_param_table(),
                                       atd_engine_map_param_table()};
    for (size_t t = 0; t < sizeof tables / sizeof tables[0]; t++) {
        for (size_t i = 0; i < tables[t]->count; i++) {
            const atd_param_desc *d = &tables[t]->entries[i];
            char row[256];
            snprintf(row, sizeof row, "| `%s` | %s |", d->key, d->unit);
            int found = strstr(doc, row) != NULL;
            if (!found) {
                fprintf(stderr, "docs/file-formats.md lacks the row \"%s\" (group %s)\n", row,
                        tables[t]->group);
            }
            ATD_CHECK(found);
        }
    }
    free(doc);
    ATD_TEST_END();
}
