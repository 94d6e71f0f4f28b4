/* The fuzz targets without libFuzzer: every file named (or found in a directory named, sorted, dotfiles skipped)
 * goes through LLVMFuzzerTestOneInput once, in a buffer of exactly its size (ASan sees any over-read). A directory
 * that does not exist is skipped (a target without crash reproducers yet); no input at all is an error, so a
 * mistyped corpus path cannot pass. */
#define _DEFAULT_SOURCE
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv) __attribute__((weak));

static int replay_file(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    perror(path);
    return -1;
  }
  struct stat st;
  if (fstat(fileno(f), &st) != 0 || st.st_size < 0) {
    fclose(f);
    return -1;
  }
  const size_t n = (size_t)st.st_size;
  uint8_t *buf = malloc(n ? n : 1);
  const int ok = buf && fread(buf, 1, n, f) == n;
  fclose(f);
  if (ok) LLVMFuzzerTestOneInput(buf, n);
  free(buf);
  if (!ok) fprintf(stderr, "%s: read failed\n", path);
  return ok ? 1 : -1;
}

static int dotfile(const struct dirent *e) { return e->d_name[0] != '.'; }

int main(int argc, char **argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  long inputs = 0;
  for (int i = 1; i < argc; i++) {
    struct stat st;
    if (stat(argv[i], &st) != 0) {
      printf("%s: absent, skipped\n", argv[i]);
      continue;
    }
    if (!S_ISDIR(st.st_mode)) {
      if (replay_file(argv[i]) < 0) return 1;
      inputs++;
      continue;
    }
    struct dirent **names;
    const int n = scandir(argv[i], &names, dotfile, alphasort);
    if (n < 0) {
      perror(argv[i]);
      return 1;
    }
    long here = 0;
    for (int k = 0; k < n; k++) {
      char path[4096];
      snprintf(path, sizeof path, "%s/%s", argv[i], names[k]->d_name);
      free(names[k]);
      if (stat(path, &st) != 0 || !S_ISREG(st.st_mode)) continue;
      if (replay_file(path) < 0) return 1;
      here++;
    }
    free(names);
    printf("%s: %ld inputs\n", argv[i], here);
    inputs += here;
  }
  if (inputs == 0) {
    fprintf(stderr, "no inputs replayed\n");
    return 1;
  }
  printf("replayed %ld inputs\n", inputs);
  return 0;
}
