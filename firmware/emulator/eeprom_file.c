/* EEPROM persistence: the chip's 1 KiB loaded from a file at start, written back atomically.
 * The file is RIG_EEPROM_MAGIC followed by the image, so that a file which is not an emulated
 * EEPROM (a typo in --eeprom) is refused instead of overwritten; a symbolic link, a folder or
 * anything but a regular file is refused too (the atomic rename would replace the link).
 * Note: simavr's AVR_IOCTL_EEPROM_SET/GET return -1 even when they succeed (no module answers
 * "handled" through the ioctl chain), so their result is not checked. */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <avr_eeprom.h>

#include "rig.h"

int eeprom_peek(rig_t *rig, unsigned addr, uint8_t *out, unsigned n) {
  if (addr + n > RIG_EEPROM_SIZE || n == 0) return -1;
  avr_eeprom_desc_t d = {.ee = out, .offset = (uint16_t)addr, .size = n};
  avr_ioctl(rig->avr, AVR_IOCTL_EEPROM_GET, &d);
  return 0;
}

int eeprom_poke(rig_t *rig, unsigned addr, const uint8_t *data, unsigned n) {
  if (addr + n > RIG_EEPROM_SIZE || n == 0) return -1;
  avr_eeprom_desc_t d = {.ee = (uint8_t *)data, .offset = (uint16_t)addr, .size = n};
  avr_ioctl(rig->avr, AVR_IOCTL_EEPROM_SET, &d);
  return 0;
}

static const char magic[] = RIG_EEPROM_MAGIC;
#define MAGIC_LEN (sizeof magic - 1)

/* Missing file: a blank chip (all 0xFF), whatever the ELF's .eeprom section says (a bootloader
 * upload does not program the EEPROM either). A shorter image fills the start. */
int eeprom_load(rig_t *rig, char *err, size_t errlen) {
  uint8_t image[RIG_EEPROM_SIZE];
  memset(image, 0xFF, sizeof image);
  if (rig->opt.eeprom) {
    const char *path = rig->opt.eeprom;
    struct stat st;
    if (lstat(path, &st) == 0 && !S_ISREG(st.st_mode)) {
      snprintf(err, errlen, "--eeprom %s: %s, not an EEPROM image file", path,
               S_ISLNK(st.st_mode)   ? "a symbolic link"
               : S_ISDIR(st.st_mode) ? "a folder"
                                     : "not a regular file");
      return -1;
    }
    FILE *f = fopen(path, "rb");
    if (f) {
      char head[MAGIC_LEN];
      size_t got = fread(head, 1, MAGIC_LEN, f);
      if (got != MAGIC_LEN || memcmp(head, magic, MAGIC_LEN) != 0) {
        fclose(f);
        snprintf(err, errlen, "--eeprom %s: not an emulated EEPROM image (no '%.15s' header): left untouched",
                 path, magic);
        return -1;
      }
      size_t n = fread(image, 1, sizeof image, f);
      int extra = fgetc(f) != EOF;
      fclose(f);
      if (extra) {
        snprintf(err, errlen, "--eeprom %s: larger than the %u bytes of the %s", path, RIG_EEPROM_SIZE,
                 RIG_MCU);
        return -1;
      }
      (void)n;
    } else if (errno != ENOENT) {
      snprintf(err, errlen, "--eeprom %s: %s", rig->opt.eeprom, strerror(errno));
      return -1;
    }
  }
  eeprom_poke(rig, 0, image, sizeof image);
  return 0;
}

int eeprom_save(rig_t *rig) {
  if (!rig->opt.eeprom) return 0;
  uint8_t image[RIG_EEPROM_SIZE];
  eeprom_peek(rig, 0, image, sizeof image);
  char tmp[4096];
  snprintf(tmp, sizeof tmp, "%s.tmp.%ld", rig->opt.eeprom, (long)getpid());
  FILE *f = fopen(tmp, "wb");
  if (!f || fwrite(magic, 1, MAGIC_LEN, f) != MAGIC_LEN ||
      fwrite(image, 1, sizeof image, f) != sizeof image || fflush(f) != 0 || fsync(fileno(f)) != 0) {
    fprintf(stderr, "rig-emulator: cannot write %s: %s\n", tmp, strerror(errno));
    if (f) fclose(f);
    unlink(tmp);
    return -1;
  }
  fclose(f);
  if (rename(tmp, rig->opt.eeprom) != 0) {
    fprintf(stderr, "rig-emulator: cannot replace %s: %s\n", rig->opt.eeprom, strerror(errno));
    unlink(tmp);
    return -1;
  }
  return 0;
}
