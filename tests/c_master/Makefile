# The C master of the memory check (issue 13): `make -C tests/c_master`.
# FMI_HEADERS: the FMI 2.0 headers that fmpy ships (fmpy/c-code).
PYTHON ?= python3
FMI_HEADERS ?= $(shell $(PYTHON) -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "c-code"))')
CFLAGS ?= -O1 -g -Wall -Wextra -Werror -std=c99 -D_GNU_SOURCE
# The GUIDs of the built FMUs (../../fmu/*.fmu).
GUID = $(shell $(PYTHON) -c 'import sys; from fmpy import read_model_description as r; print(r(sys.argv[1]).guid)' ../../fmu/$(1).fmu)
GUIDS = -DLARYNGOSCOPY_GUID='"$(call GUID,Laryngoscopy)"' -DCONTROLLER_GUID='"$(call GUID,HandForceController)"'

c_master: c_master.c
	$(CC) $(CFLAGS) $(GUIDS) -I$(FMI_HEADERS) -o $@ $< -ldl

clean:
	rm -f c_master
.PHONY: clean
