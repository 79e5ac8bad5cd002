// The Feature net section: the feature pairs and chains picked on A and B (a FeatureFileBuilder,
// edited through a PickSession), the chain previews, the feature file's save and load, and the
// decomposition (its patches painted on both meshes). Emits
//   'change' ( what )  — the net was edited: what is 'net' (features, chains, mode, options) or
//                        'trajectory' (a tangent); App keeps the session and drops stale messages
// Before the first try it says what the net still needs (netGuidance); after a failed net
// completion it marks where features are most likely missing (farthestFromFeatures).
// Suggest pairs asks the server for more pairs (POST /jobs/suggest): they show as ghosts
// (Suggestions.js) to accept, move or drop. Every edit of the net or the ghosts can be undone
// (Undo, Ctrl+Z).

import { Vector3 } from 'three';
import { Emitter } from '../app/Emitter.js';
import { $, guarded, saveBlob } from '../app/dom.js';
import { patchColor } from '../view/SurfaceMesh.js';
import { paintPatches } from '../view/PatchPainter.js';
import { FeatureFileBuilder } from './FeatureFileBuilder.js';
import { farthestFromFeatures, netGuidance, netProblem } from './guidance.js';
import { PickSession } from './PickSession.js';
import { SuggestionSet, confidenceText, splitSuggested } from './Suggestions.js';

const SIDES = [ 'a', 'b' ];
const NO_HIGHLIGHT = () => ( { feature: - 1, patch: - 1, chain: null } );
const DOUBLE_CLICK_MS = 600; // a pick this recent is undone by a double-click (which refits the view)
const UNDO_LIMIT = 100; // edits kept for Undo
export const SUGGEST_COUNT_DEFAULT = 8; // the server's default count too

export class NetEditor extends Emitter {

	/**
	 * @param api     the ApiClient (chain previews, decomposition)
	 * @param views   { a, b }: the Viewports of meshes A and B (picks come from them, the net is drawn on them)
	 * @param meshId  ( side ) => id of the mesh chosen for that side, or null
	 * @param report  { info( text ), warn( text ), error( e, scope ), clearScopes( scopes ) }: messages on the page
	 * @param meshRecord ( side ) => the mesh record chosen for that side ({ id, name, genus }), or null
	 */
	constructor( { api, views, meshId, report, meshRecord = () => null } ) {

		super();
		this.api = api;
		this.views = views;
		this.meshId = meshId;
		this.meshRecord = meshRecord;
		this.report = report;
		this.gaps = null; // { a, b }: vertices farthest from every feature, after a failed completion
		this._undo = null; // { at, text, pending, selected, sequence }: the net before the last pick
		this.net = new FeatureFileBuilder();
		this.session = new PickSession( this.net );
		this.pathCache = { a: new Map(), b: new Map() }; // "from-to" -> { value: path | null, promise }
		this.decomposition = null;
		this.highlight = NO_HIGHLIGHT(); // the feature and patch an error named
		this.suggestions = new SuggestionSet();
		this.history = []; // [{ label, net, suggestions, session }]: the state before each edit (Undo)

	}

	// ---- undo -----------------------------------------------------------------------------

	_state() {

		return {
			net: JSON.stringify( this.net.toJSON() ),
			suggestions: this.suggestions.snapshot(),
			session: { pending: this.session.pending, selected: this.session.selected, sequence: this.session.sequence.slice() },
		};

	}

	/**
	 * Runs `edit` and keeps the state before it for Undo when it changed the net or the ghosts.
	 * Returns what `edit` returned.
	 */
	_recorded( label, edit ) {

		const before = this._state();
		const out = edit();
		const after = this._state();
		if ( after.net !== before.net || after.suggestions !== before.suggestions ) {

			this.history.push( { label, ...before } );
			if ( this.history.length > UNDO_LIMIT ) this.history.shift();

		}

		this._renderUndo();
		return out;

	}

	/** Takes back the last edit of the net or the ghosts; returns its label, or null when none. */
	undo() {

		const last = this.history.pop();
		if ( ! last ) {

			$( 'pick-hint' ).textContent = 'Nothing to undo. ' + this.session.hint();
			this._renderUndo();
			return null;

		}

		this._restoreState( last );
		this.redraw();
		$( 'pick-hint' ).textContent = 'Undid: ' + last.label + '. ' + this.session.hint();
		this.emit( 'change', 'net' );
		return last.label;

	}

	_restoreState( state ) {

		const mode = this.session.mode;
		this.net.parse( state.net );
		this.suggestions.restore( state.suggestions );
		Object.assign( this.session, { pending: state.session.pending, selected: state.session.selected, sequence: state.session.sequence.slice() } );
		this.session.mode = mode;
		this.decomposition = null;
		this.gaps = null;

	}

	_renderUndo() {

		const last = this.history[ this.history.length - 1 ];
		const button = $( 'undo-net' );
		button.disabled = ! last;
		button.title = last ? 'Undo: ' + last.label + ' (Ctrl+Z)' : 'Nothing to undo';

	}

	// ---- edits ----------------------------------------------------------------------------

	setMode( mode ) {

		this.session.setMode( mode );
		this.net.setCompleteNet( mode === 'pairs' );
		const radio = $( 'mode' ).querySelector( 'input[value="' + mode + '"]' );
		if ( radio ) radio.checked = true;
		this.redraw();
		this.emit( 'change', 'net' );
		return this;

	}

	setTool( tool ) {

		this.session.setTool( tool );
		this.redraw();
		return this;

	}

	/** A click on a vertex of side `side` ({ vertexId }), as the current tool and mode say. */
	pick( side, pick ) {

		try {

			const historyBefore = this.history.length;
			this._undo = { at: Date.now(), text: JSON.stringify( this.net.toJSON() ), suggestions: this.suggestions.snapshot(), pending: this.session.pending, selected: this.session.selected, sequence: this.session.sequence.slice() };
			if ( this._pickGhost( side, pick.vertexId ) ) {

				this._undo.history = this.history.length > historyBefore;
				return;

			}

			const chainHit = this._chainAt( side, pick.vertexId );
			const result = this._recorded( this._pickLabel( side, pick.vertexId ), () => this.session.pick( side, pick.vertexId, chainHit ) );
			this._undo.history = this.history.length > historyBefore;
			this.decomposition = null;
			this.gaps = null;
			this.redraw();
			if ( result && result.message ) $( 'pick-hint' ).textContent = result.message + ' ' + this.session.hint();
			this.emit( 'change', 'net' );

		} catch ( e ) {

			this.report.error( e, 'net' );

		}

	}

	_pickLabel( side, vertex ) {

		const tool = { 'pick': 'pick', 'remove-chain': 'remove chain', 'split-chain': 'split chain', 'move-feature': 'move', 'delete-feature': 'delete' }[ this.session.tool ] || this.session.tool;
		return tool + ' on ' + side.toUpperCase() + ' at vertex ' + vertex;

	}

	/**
	 * A pick that moves a ghost: while a ghost waits to be moved (its A or B button, or the move
	 * tool on a ghost), the pick on that side puts it there. Returns true when the pick was that.
	 */
	_pickGhost( side, vertex ) {

		const ghosts = this.suggestions;
		const S = side.toUpperCase();
		if ( ghosts.moving ) {

			const { id, side: want } = ghosts.moving;
			if ( want !== side ) {

				$( 'pick-hint' ).textContent = 'Click on ' + want.toUpperCase() + ' where suggestion s' + id + ' goes (Esc cancels).';
				return true;

			}

			this._recorded( 'move suggestion s' + id + ' on ' + S, () => ghosts.moveTo( side, vertex, this.net ) );
			this.redraw();
			$( 'pick-hint' ).textContent = 'Moved suggestion s' + id + ' on ' + S + ' to vertex ' + vertex + '. ' + this.session.hint();
			return true;

		}

		if ( this.session.tool === 'move-feature' && this.session.selected === null ) {

			const id = ghosts.findAt( side, vertex );
			if ( id >= 0 ) {

				ghosts.startMove( id, side );
				this.redraw();
				$( 'pick-hint' ).textContent = 'Now click where suggestion s' + id + ' goes on ' + S + ' (Esc cancels).';
				return true;

			}

		}

		return false;

	}

	// ---- suggested pairs ------------------------------------------------------------------

	/**
	 * Asks the server for `count` more pairs from the ones picked so far (none: it aligns the
	 * meshes by their principal axes); they replace the ghosts shown. Resolves to the ghosts.
	 */
	async suggest( count = SUGGEST_COUNT_DEFAULT ) {

		this.report.clearScopes( [ 'suggest' ] );
		if ( ! this.meshId( 'a' ) || ! this.meshId( 'b' ) ) {

			this.report.error( new Error( 'Choose or upload both meshes first.' ), 'suggest' );
			return null;

		}

		const n = Math.max( 1, Math.min( 100, Math.round( Number( count ) ) || SUGGEST_COUNT_DEFAULT ) );
		const button = $( 'suggest-pairs' );
		button.disabled = true;
		try {

			const body = await this.api.suggest( this.meshId( 'a' ), this.meshId( 'b' ), this.net.toJSON(), n );
			this._recorded( 'suggest ' + n + ' pairs', () => this.suggestions.setFromResponse( body, this.net ) );
			this.redraw();
			const got = this.suggestions.items;
			const low = got.filter( ( g ) => g.low ).length;
			if ( ! got.length ) this.report.warn( 'No pairs to suggest' + ( this.suggestions.skipped ? ' (' + this.suggestions.skipped + ' fell on picked features)' : '' ) + '.', 'suggest' );
			else this.report.info( got.length + ' suggested pair' + ( got.length > 1 ? 's' : '' ) + ( low ? ' (' + low + ' of low confidence, drawn faint)' : '' ) + ': accept, move or drop them under Suggest pairs; accepted ones become feature pairs.', 'suggest' );
			return got;

		} catch ( e ) {

			this.report.error( e, 'suggest' );
			return null;

		} finally {

			button.disabled = false;

		}

	}

	/** Ghost `id` becomes an ordinary feature pair; returns its feature index. */
	acceptSuggestion( id ) {

		try {

			const feature = this._recorded( 'accept suggestion s' + id, () => this.suggestions.accept( id, this.net ) );
			this._netEdited();
			$( 'pick-hint' ).textContent = 'Suggestion s' + id + ' is feature ' + feature + ' now. ' + this.session.hint();
			return feature;

		} catch ( e ) {

			this.report.error( e, 'suggest' );
			return - 1;

		}

	}

	/** Every ghost becomes a feature pair (those whose vertex is a feature already stay, said so). */
	acceptAllSuggestions() {

		const { accepted, refused } = this._recorded( 'accept ' + this.suggestions.size + ' suggestions', () => this.suggestions.acceptAll( this.net ) );
		if ( accepted.length ) this._netEdited();
		else this.redraw();
		$( 'pick-hint' ).textContent = 'Accepted ' + accepted.length + ' suggestion' + ( accepted.length === 1 ? '' : 's' ) + '. ' + this.session.hint();
		for ( const r of refused ) this.report.warn( 'Suggestion s' + r.id + ' stays a ghost: ' + r.reason + '.', 'suggest' );
		return accepted.map( ( a ) => a.feature );

	}

	dropSuggestion( id ) {

		this._recorded( 'drop suggestion s' + id, () => this.suggestions.drop( id ) );
		this.redraw();

	}

	dropAllSuggestions() {

		this._recorded( 'drop ' + this.suggestions.size + ' suggestions', () => this.suggestions.dropAll() );
		this.redraw();

	}

	/** The next pick on `side` moves that side of ghost `id` (Esc cancels). */
	moveSuggestion( id, side ) {

		this.suggestions.startMove( id, side );
		this.redraw();
		$( 'pick-hint' ).textContent = 'Click on ' + side.toUpperCase() + ' where suggestion s' + id + ' goes (Esc cancels).';

	}

	/** Shows ghost `id` as the one looked at (bigger on both meshes, marked in the list); null: none. */
	selectSuggestion( id ) {

		this.suggestions.select( this.suggestions.selected === id ? null : id );
		this.redraw();

	}

	/** After an edit of the net outside a pick: the decomposition is stale; redraw and say so. */
	_netEdited() {

		this.decomposition = null;
		this.gaps = null;
		this.redraw();
		this.emit( 'change', 'net' );

	}

	/** A double-click refits the view: the pick its first click made is taken back. */
	undoPickForDoubleClick() {

		const u = this._undo;
		this._undo = null;
		if ( ! u || Date.now() - u.at > DOUBLE_CLICK_MS ) return false;
		if ( u.history ) this.history.pop(); // the pick's own Undo entry goes with it
		this._restoreState( { net: u.text, suggestions: u.suggestions, session: u } );
		this._renderUndo();
		this.redraw();
		$( 'pick-hint' ).textContent = 'Double-click refits the view (no pick). ' + this.session.hint();
		this.emit( 'change', 'net' );
		return true;

	}

	/** A click that hit no surface (the background or a silhouette edge). */
	missed( side ) {

		$( 'pick-hint' ).textContent = 'That click on ' + side.toUpperCase() + ' missed the surface (background or a silhouette edge): click on the mesh itself. ' + this.session.hint();

	}

	finishChain() {

		try {

			this._recorded( 'finish the ' + ( this.session.mode === 'loop' ? 'loop' : 'multi-chain' ), () => this.session.finish() );
			this.redraw();
			this.emit( 'change', 'net' );

		} catch ( e ) {

			$( 'pick-hint' ).textContent = e.message.replace( /^PickSession: /, '' ).replace( /^./, ( c ) => c.toUpperCase() ) + '.';

		}

	}

	/** Drops the pick waiting for its other end, or a ghost's move (Escape). */
	cancelPending() {

		this.session.cancelPending();
		this.suggestions.cancelMove();
		this.redraw();

	}

	clear() {

		this._recorded( 'clear the net', () => {

			this.net.clear();
			this.suggestions.dropAll();

		} );
		this.session.reset();
		this.decomposition = null;
		this.gaps = null;
		this.highlight = NO_HIGHLIGHT();
		this.redraw();
		this.emit( 'change', 'net' );

	}

	/** Sets the trajectory of one feature (a tangent handle was dragged). */
	setTrajectory( feature, trajectory ) {

		this.net.setTrajectory( feature, trajectory );
		this.emit( 'change', 'trajectory' );

	}

	/**
	 * Mesh `side` is now another mesh: its previews are stale and the decomposition is gone.
	 * (App has cleared the net before, after asking; a net that still points past the mesh's
	 * vertices is dropped here.)
	 */
	meshChanged( side ) {

		this.pathCache[ side ].clear();
		this.decomposition = null;
		this.gaps = null;
		// Ghosts and undo steps name vertices of the old mesh.
		this.suggestions.dropAll();
		this.history = [];
		this._renderUndo();
		if ( ! this.fits( side ) ) {

			this.net.clear();
			this.session.reset();
			this.report.warn( 'The feature net did not fit mesh ' + side.toUpperCase() + ' (vertex ids past its end): cleared it.', 'net' );
			this.emit( 'change', 'net' );

		}

		this.redraw();

	}

	/** Whether every vertex id of the net exists on the mesh shown as `side` (true without a mesh). */
	fits( side ) {

		const s = this.views[ side ].surface;
		if ( ! s || ! Number.isInteger( s.vertexCount ) ) return true;
		return this.net.features.every( ( f ) => ! Number.isInteger( f[ side ] ) || f[ side ] < s.vertexCount );

	}

	/** Puts back a net kept across a reload (feature file JSON) and its mode; false when it does not fit the meshes. */
	restore( json, mode ) {

		try {

			this.net.fromJSON( json );

		} catch ( e ) {

			this.net.clear();
			return false;

		}

		if ( ! this.fits( 'a' ) || ! this.fits( 'b' ) ) {

			this.net.clear();
			return false;

		}

		this.session.reset();
		this.history = [];
		this.setMode( mode || ( this.net.options.complete_net ? 'pairs' : 'single' ) );
		return true;

	}

	/** Marks, on both meshes, the vertex farthest from every feature (where one is most likely missing). */
	showGaps() {

		const out = {};
		for ( const side of SIDES ) {

			const s = this.views[ side ].surface;
			out[ side ] = s ? farthestFromFeatures( s.positions, this.net.features.map( ( f ) => f[ side ] ) ) : - 1;

		}

		this.gaps = out;
		this.redraw();
		return out;

	}

	// ---- the feature file -----------------------------------------------------------------

	/**
	 * Saves the net as features.json; returns its text. The file also names the meshes, in a
	 * top-level "meshes": { a: { id, name }, b: { id, name } } that the page strips before it
	 * sends a net (the server's feature parser and features.schema.json reject unknown fields).
	 */
	save() {

		const meshes = {};
		for ( const side of SIDES ) {

			const r = this.meshRecord( side );
			if ( r ) meshes[ side ] = { id: r.id, name: r.name };

		}

		const text = JSON.stringify( { ...this.net.toJSON(), meshes }, null, 2 );
		saveBlob( new Blob( [ text ], { type: 'application/json' } ), 'features.json', 1000 );
		return text;

	}

	/** Loads a feature file (text or a parsed object; a "meshes" field is ignored here, see App.loadFeatures). */
	load( text ) {

		const parsed = typeof text === 'string' ? JSON.parse( text ) : { ...text };
		delete parsed.meshes;
		// A file with suggestions (polymorph suggest --out): its suggested pairs come back as ghosts.
		const { net: json, ghosts } = splitSuggested( parsed );
		this._recorded( 'load a feature file', () => {

			this.net.fromJSON( json );
			this.suggestions.dropAll();
			if ( ghosts ) this.suggestions.setFromResponse( { suggestions: ghosts }, this.net );
			// 3D points snap to the nearest vertex, as the engine does.
			for ( const f of this.net.features ) {

				if ( Array.isArray( f.a ) && this.views.a.surface ) f.a = this.views.a.surface.nearestVertex( f.a );
				if ( Array.isArray( f.b ) && this.views.b.surface ) f.b = this.views.b.surface.nearestVertex( f.b );

			}

		} );
		this.gaps = null;

		this.session.reset();
		this.decomposition = null;
		$( 'mode' ).querySelector( 'input[value="' + ( this.net.options.complete_net ? 'pairs' : 'single' ) + '"]' ).checked = true;
		this.session.setMode( this.net.options.complete_net ? 'pairs' : 'single' );
		this.redraw();
		this.emit( 'change', 'net' );
		this.report.info( 'Loaded ' + this.net.features.length + ' features, ' + this.net.edges().length + ' chains' + ( this.suggestions.size ? ' and ' + this.suggestions.size + ' suggested pairs (ghosts to accept, move or drop)' : '' ) + '.', 'net' );
		if ( ! this.fits( 'a' ) || ! this.fits( 'b' ) ) this.report.warn( 'The loaded net has vertex ids past the end of the meshes shown: choose the meshes it was made for.', 'net' );

	}

	// ---- what other parts read ------------------------------------------------------------

	/**
	 * What a decomposition or job needs: { a, b } mesh ids and the feature file; or null, after
	 * saying what is missing.
	 */
	inputs() {

		if ( ! this.meshId( 'a' ) || ! this.meshId( 'b' ) ) {

			this.report.error( new Error( 'Choose or upload both meshes first.' ), 'net' );
			return null;

		}

		if ( this.net.features.length === 0 ) {

			this.report.error( new Error( 'Pick at least one feature pair (click a vertex on A, then on B).' ), 'net' );
			return null;

		}

		const r = this.meshRecord( 'a' );
		const problem = netProblem( { genus: r ? r.genus : null, pairsOnly: !! this.net.options.complete_net, features: this.net.features.length, chains: this.net.edges().length } );
		if ( problem ) {

			this.report.error( new Error( problem ), 'net' );
			return null;

		}

		return { a: this.meshId( 'a' ), b: this.meshId( 'b' ), net: this.net.toJSON() };

	}

	/** The trajectories of the feature file (for PUT trajectories). */
	trajectories() {

		return this.net.toJSON().trajectories || [];

	}

	/**
	 * Feature ends for the morph view's tangent handles: A positions from mesh A, B positions from
	 * mesh B, with the trajectories' tangents; null while a mesh is missing.
	 */
	featureEnds() {

		const sa = this.views.a.surface, sb = this.views.b.surface;
		if ( ! sa || ! sb ) return null;
		const features = this.decomposition ? this.decomposition.features : this.net.features;
		const list = [];
		features.forEach( ( f, i ) => {

			if ( ! Number.isInteger( f.a ) || ! Number.isInteger( f.b ) ) return;
			const t = this.net.trajectories.get( i ) || {};
			list.push( { feature: i, a: sa.position( f.a ).toArray(), b: sb.position( f.b ).toArray(), tangent_a: t.tangent_a, tangent_b: t.tangent_b } );

		} );
		return list;

	}

	// ---- highlight ------------------------------------------------------------------------

	/** Highlights the feature or patch an error named ({ feature, patch }, -1 for none). */
	showNamed( named ) {

		this.highlight = { ...NO_HIGHLIGHT(), ...named };
		this.redraw();

	}

	/** Drops the highlight without redrawing (the next redraw shows it gone). */
	resetHighlight() {

		this.highlight = NO_HIGHLIGHT();

	}

	// ---- decomposition --------------------------------------------------------------------

	async decompose() {

		this.report.clearScopes( [ 'net', 'decompose' ] );
		this.resetHighlight();
		this.gaps = null;
		const inputs = this.inputs();
		if ( ! inputs ) return null;
		try {

			const d = await this.api.decompose( inputs.a, inputs.b, inputs.net );
			this.decomposition = d;
			this.redraw();
			this.report.info( d.patches.length + ' patches (' + d.chains.length + ' chains' + ( d.chains.some( ( c ) => c.added ) ? ', ' + d.chains.filter( ( c ) => c.added ).length + ' added by completion' : '' ) + ') in ' + d.ms.toFixed( 1 ) + ' ms. Next: Run.', 'decompose' );
			for ( const w of d.warnings ) this.report.warn( w, 'decompose' );
			return d;

		} catch ( e ) {

			this.report.error( e, 'decompose' );
			this.redraw();
			return null;

		}

	}

	// ---- drawing --------------------------------------------------------------------------

	/** Draws features, pending picks, chain previews (or the routed chains and patches). */
	redraw() {

		for ( const side of SIDES ) {

			const view = this.views[ side ];
			if ( ! view.surface ) continue;
			view.clearOverlay();
			if ( this.decomposition ) {

				view.surface.colorFaces( this._facePatches( side ), ( i ) => patchColor( i ), this.highlight.patch );
				for ( const c of this.decomposition.chains ) {

					view.addPolyline( c[ 'points_' + side ], { color: c.added ? 0x99ccff : 0xff3b2f, dashed: c.added, ids: c[ 'path_' + side ], width: 3 } );

				}

			} else {

				view.surface.resetColors();
				for ( const e of this.session.allEdges() ) this._drawPreview( side, e.from, e.to );

			}

			if ( this.gaps && this.gaps[ side ] >= 0 ) view.addFeatureMarker( this.gaps[ side ], '✚ add a feature here', { color: 0x33ff99, gap: true } );

			this.net.features.forEach( ( f, i ) => {

				if ( Number.isInteger( f[ side ] ) ) {

					view.addFeatureMarker( f[ side ], String( i ), { selected: this.session.selected === i, highlight: this.highlight.feature === i } );

				}

			} );
			const pending = this.session.pending;
			if ( pending && pending.side === side ) view.addFeatureMarker( pending.vertex, '?' + pending.vertex, { selected: true } );
			this._drawGhosts( side );

		}

		this._renderFeatureList();
		this._renderSuggestions();
		this._renderUndo();
		$( 'pick-hint' ).textContent = this.session.hint();
		$( 'finish' ).disabled = ! this.session.canFinish();
		this.renderGuidance();

	}

	/** The ghosts of suggested pairs on one side: dimmed, numbered s1, s2, ...; confidence on hover. */
	_drawGhosts( side ) {

		const view = this.views[ side ];
		const count = view.surface && Number.isInteger( view.surface.vertexCount ) ? view.surface.vertexCount : Infinity;
		const ghosts = this.suggestions;
		for ( const g of ghosts.items ) {

			if ( ! ( g[ side ] < count ) ) continue;
			const moving = ghosts.moving && ghosts.moving.id === g.id;
			view.addFeatureMarker( g[ side ], 's' + g.id + ( moving && ghosts.moving.side === side ? ' → ?' : '' ), {
				ghost: true,
				low: g.low,
				selected: ghosts.selected === g.id,
				title: this._ghostTitle( g ),
				onClick: () => this.selectSuggestion( g.id ),
			} );

		}

	}

	_ghostTitle( g ) {

		return 'Suggestion s' + g.id + ': A ' + g.a + ' ↔ B ' + g.b + ', ' + confidenceText( g ) + '. Accept, move or drop it under Suggest pairs.';

	}

	/** The ghosts' list under Suggest pairs: accept (✓), repick A or B, drop (✕) each; all at once. */
	_renderSuggestions() {

		const ghosts = this.suggestions;
		const box = $( 'suggestion-box' );
		box.className = 'suggestions' + ( ghosts.size ? '' : ' empty' );
		const low = ghosts.items.filter( ( g ) => g.low ).length;
		$( 'suggestion-summary' ).textContent = ghosts.size ? ghosts.size + ' suggested' + ( low ? ', ' + low + ' doubtful' : '' ) + ' (% = confidence)' : '';
		const list = $( 'suggestion-list' );
		list.textContent = '';
		for ( const g of ghosts.items ) {

			const li = document.createElement( 'li' );
			li.className = 'ghost-row' + ( g.low ? ' low' : '' ) + ( ghosts.selected === g.id ? ' selected' : '' );
			li.title = this._ghostTitle( g );
			const text = document.createElement( 'span' );
			text.className = 'ghost-text';
			text.textContent = 's' + g.id + ' · A ' + g.a + ' ↔ B ' + g.b + ' · ' + ( g.moved ? 'moved' : g.confidence === null ? '?' : Math.round( 100 * g.confidence ) + '%' );
			text.addEventListener( 'click', () => this.selectSuggestion( g.id ) );
			li.appendChild( text );
			const moving = ghosts.moving && ghosts.moving.id === g.id ? ghosts.moving.side : null;
			for ( const [ label, title, action, on ] of [
				[ '✓', 'Accept: make it a feature pair', () => this.acceptSuggestion( g.id ), false ],
				[ 'A', 'Move its A side: then click the vertex on A', () => this.moveSuggestion( g.id, 'a' ), moving === 'a' ],
				[ 'B', 'Move its B side: then click the vertex on B', () => this.moveSuggestion( g.id, 'b' ), moving === 'b' ],
				[ '✕', 'Drop it', () => this.dropSuggestion( g.id ), false ],
			] ) {

				const b = document.createElement( 'button' );
				b.className = 'mini' + ( on ? ' on' : '' );
				b.textContent = label;
				b.title = title;
				b.dataset.ghost = String( g.id );
				b.addEventListener( 'click', action );
				li.appendChild( b );

			}

			list.appendChild( li );

		}

	}

	/** What the net still needs, under the mode buttons. */
	renderGuidance() {

		const ra = this.meshRecord( 'a' ), rb = this.meshRecord( 'b' );
		const g = netGuidance( { genus: { a: ra ? ra.genus : null, b: rb ? rb.genus : null }, mode: this.session.mode, features: this.net.features.length, chains: this.net.edges().length, decomposed: !! this.decomposition } );
		const el = $( 'net-guidance' );
		el.textContent = g.text;
		el.className = 'guidance ' + g.level;
		return g;

	}

	/** Resolves when every requested chain preview has arrived. */
	async previewsSettled() {

		for ( ; ; ) {

			const pending = [ ...this.pathCache.a.values(), ...this.pathCache.b.values() ].filter( ( e ) => ! e.value && ! e.failed );
			if ( ! pending.length ) return;
			await Promise.all( pending.map( ( e ) => e.promise ) );

		}

	}

	_chainAt( side, vertexId ) {

		// The chain whose preview path passes nearest to the vertex (for remove/split tools).
		const surface = this.views[ side ].surface;
		const p = surface.position( vertexId );
		let best = null, bestD = Infinity;
		for ( const e of this.net.edges() ) {

			const path = this._cachedPath( side, e.from, e.to );
			if ( ! path ) continue;
			path.points.forEach( ( q, k ) => {

				const d = p.distanceToSquared( new Vector3().fromArray( q ) );
				if ( d < bestD ) {

					bestD = d;
					best = { from: e.from, to: e.to, index: k, path, otherPath: this._cachedPath( side === 'a' ? 'b' : 'a', e.from, e.to ) };

				}

			} );

		}

		if ( ! best || Math.sqrt( bestD ) > this.views[ side ].radius * 0.08 ) return null;
		return best;

	}

	_pathKey( side, i, j ) {

		const f = this.net.features;
		return f[ i ][ side ] + '-' + f[ j ][ side ];

	}

	_cachedPath( side, i, j ) {

		const entry = this.pathCache[ side ].get( this._pathKey( side, i, j ) );
		return entry && entry.value ? entry.value : null;

	}

	_drawPreview( side, i, j ) {

		const f = this.net.features;
		if ( ! f[ i ] || ! f[ j ] ) return;
		const from = f[ i ][ side ], to = f[ j ][ side ];
		if ( ! Number.isInteger( from ) || ! Number.isInteger( to ) ) return;
		const key = from + '-' + to;
		let entry = this.pathCache[ side ].get( key );
		if ( ! entry ) {

			// A failed preview stays failed (it is not asked again until the mesh or the net changes
			// it): asking again on every redraw made a request loop.
			entry = { value: null, promise: null, failed: false };
			const cache = this.pathCache[ side ];
			entry.promise = this.api.path( this.meshId( side ), from, to ).then( ( p ) => {

				entry.value = p;
				if ( cache.get( key ) === entry ) this.redraw();

			} ).catch( ( e ) => {

				entry.failed = true;
				if ( cache.get( key ) === entry ) this.report.error( e, 'net' );

			} );
			this.pathCache[ side ].set( key, entry );

		}

		const named = this.highlight.chain && ( ( this.highlight.chain[ 0 ] === i && this.highlight.chain[ 1 ] === j ) || ( this.highlight.chain[ 0 ] === j && this.highlight.chain[ 1 ] === i ) );
		if ( entry.value ) this.views[ side ].addPolyline( entry.value.points, { color: named ? 0xff2a2a : 0xff8844, ids: entry.value.vertices, width: named ? 5 : 2.5 } );

	}

	/** Patch of every displayed face of one side, from the decomposition's chains (cached). */
	_facePatches( side ) {

		const d = this.decomposition;
		d._painted = d._painted || {};
		if ( ! d._painted[ side ] ) {

			const s = this.views[ side ].surface;
			const out = paintPatches( s.cornerIds, s.positions, d, side, { locateFace: ( p ) => s.locateFace( p ) } );
			if ( out.unmatched.length ) this.report.warn( 'Mesh ' + side.toUpperCase() + ': could not place patch' + ( out.unmatched.length > 1 ? 'es ' : ' ' ) + out.unmatched.join( ', ' ) + ' on the display mesh.' );
			d._painted[ side ] = out.facePatch;

		}

		return d._painted[ side ];

	}

	_renderFeatureList() {

		const list = $( 'feature-list' );
		list.textContent = '';
		this.net.features.forEach( ( f, i ) => {

			const li = document.createElement( 'li' );
			li.value = i;
			const chains = this.net.edges().filter( ( e ) => e.from === i || e.to === i ).length;
			li.textContent = 'A ' + JSON.stringify( f.a ) + ' ↔ B ' + JSON.stringify( f.b ) + ( chains ? ' · ' + chains + ' chain' + ( chains > 1 ? 's' : '' ) : '' );
			if ( this.session.selected === i ) li.className = 'selected';
			if ( this.highlight.feature === i ) li.className = 'highlight';
			list.appendChild( li );

		} );

	}

	// ---- controls -------------------------------------------------------------------------

	/** Listens to picks in the two views and to the section's radios, buttons and file input. */
	bindControls() {

		const guard = guarded( ( e ) => this.report.error( e ) );
		this.views.a.onPick( ( p ) => this.pick( 'a', p ) );
		this.views.b.onPick( ( p ) => this.pick( 'b', p ) );
		for ( const side of SIDES ) {

			this.views[ side ].onMiss( () => this.missed( side ) );
			this.views[ side ].onDoubleClick( () => this.undoPickForDoubleClick() );

		}

		for ( const r of document.querySelectorAll( 'input[name="mode"]' ) ) r.addEventListener( 'change', () => this.setMode( r.value ) );
		for ( const r of document.querySelectorAll( 'input[name="tool"]' ) ) r.addEventListener( 'change', () => this.setTool( r.value ) );
		$( 'finish' ).addEventListener( 'click', () => this.finishChain() );
		$( 'clear-net' ).addEventListener( 'click', () => this.clear() );
		$( 'undo-net' ).addEventListener( 'click', () => this.undo() );
		$( 'suggest-pairs' ).addEventListener( 'click', guard( () => this.suggest( parseInt( $( 'suggest-count' ).value, 10 ) ) ) );
		$( 'accept-all-suggestions' ).addEventListener( 'click', () => this.acceptAllSuggestions() );
		$( 'drop-all-suggestions' ).addEventListener( 'click', () => this.dropAllSuggestions() );
		$( 'decompose' ).addEventListener( 'click', guard( () => this.decompose() ) );
		$( 'save-features' ).addEventListener( 'click', () => this.save() );
		$( 'load-features' ).addEventListener( 'change', guard( async ( e ) => {

			const file = e.target.files[ 0 ];
			e.target.value = '';
			if ( ! file ) return;
			const text = await file.text();
			if ( this.onLoadFile ) await this.onLoadFile( text, file.name );
			else this.load( text );

		} ) );
		return this;

	}

}
