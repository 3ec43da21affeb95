# fastsegm: the DAG that regenerates the paper's tables, plots and timing CSVs.
# Contents page only: the rules live in workflow/rules/, one file per stage.
#   snakemake --cores 2                                    # tiny scale (synthetic data)
#   snakemake --cores 2 --configfile workflow/config/paper.yaml   # the paper's datasets
from snakemake.utils import min_version, validate

min_version("8.0")


configfile: "workflow/config/default.yaml"


validate(config, "workflow/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"
include: "workflow/rules/data.smk"


rule all:
    input:
        all_outputs(),
