"""The paper's study: the analyses of Exp.1-9 and of the Moving AI campaign, the paper's
published numbers (`published`, `published_dev`) and the development helpers they share.
Imports: the analysis framework, records.schema, campaign.spec, util and errors."""
