# The three.js web client: bakes the sample Suzanne, projects the studio
# probe and assembles the page with three.js copied from the npm package
# (npm ci --prefix tests/npm first). Run from the repository:
#   make -C samples/web          # the page in samples/web/out/
#   make -C samples/web serve    # http://127.0.0.1:8000/ (Ctrl-C stops it)
SHBAKE ?= ../../build/tools/shbake
NODE ?= node
THREE ?= ../../tests/npm/node_modules/three
OUT ?= out
PORT ?= 8000
PAGE := index.html prt.js sh.js

.PHONY: all serve clean
all: $(OUT)/index.html $(OUT)/suzanne-prt.glb $(OUT)/studio.sh.json $(OUT)/studio.three.json

# The page and three's module files (build.mjs lists them).
$(OUT)/index.html: $(PAGE) build.mjs $(THREE)/package.json
	$(NODE) build.mjs $(OUT) --three $(THREE)

# Shadowed transfer, lmax 4: seven VEC4 attributes _PRT_0.._PRT_6 (three's
# GLTFLoader names them _prt_0.._prt_6).
$(OUT)/suzanne-prt.glb: ../suzanne-draco.glb
	@mkdir -p $(OUT)
	$(SHBAKE) -q prt $< --transfer shadowed --lmax 4 --rays 256 -o $@

# The lighting: shbake-sh/1 at lmax 4, and the lmax 2 LightProbe of --preset threejs.
$(OUT)/studio.sh.json: ../studio.exr
	@mkdir -p $(OUT)
	$(SHBAKE) -q project $< --lmax 4 -o $@

$(OUT)/studio.three.json: ../studio.exr
	@mkdir -p $(OUT)
	$(SHBAKE) -q project $< --preset threejs -o $@

# The studio probe is bright: -2.3 stops (a fifth) keeps Suzanne below white.
serve: all
	@echo "open http://127.0.0.1:$(PORT)/index.html?exposure=-2.3"
	$(NODE) serve.mjs $(OUT) $(PORT)

clean:
	rm -rf $(OUT)
