// The Feature net section: the feature pairs and chains picked on A and B (a FeatureFileBuilder,
// edited through a PickSession), the chain previews, the feature file's save and load, and the
// decomposition (its patches painted on both meshes). Emits
//   'change' ( what )  — the net was edited: what is 'net' (features, chains, mode, options) or
//                        'trajectory' (a tangent); App keeps the session and drops stale messages
// Before the first try it says what the net still needs (netGuidance); after a failed net
// completion it marks where features are most likely missing (farthestFromFeatures).

import { Vector3 } from 'three';
import { Emitter } from '../app/Emitter.js';
import { $, guarded, saveBlob } from '../app/dom.js';
import { patchColor } from '../view/SurfaceMesh.js';
import { paintPatches } from '../view/PatchPainter.js';
import { FeatureFileBuilder } from './FeatureFileBuilder.js';
import { farthestFromFeatures, netGuidance, netProblem } from './guidance.js';
import { PickSession } from './PickSession.js';

const SIDES = [ 'a', 'b' ];
const NO_HIGHLIGHT = () => ( { feature: - 1, patch: - 1, chain: null } );
const DOUBLE_CLICK_MS = 600; // a pick this recent is undone by a double-click (which refits the view)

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

			this._undo = { at: Date.now(), text: JSON.stringify( this.net.toJSON() ), pending: this.session.pending, selected: this.session.selected, sequence: this.session.sequence.slice() };
			const chainHit = this._chainAt( side, pick.vertexId );
			const result = this.session.pick( side, pick.vertexId, chainHit );
			this.decomposition = null;
			this.gaps = null;
			this.redraw();
			if ( result && result.message ) $( 'pick-hint' ).textContent = result.message + ' ' + this.session.hint();
			this.emit( 'change', 'net' );

		} catch ( e ) {

			this.report.error( e, 'net' );

		}

	}

	/** A double-click refits the view: the pick its first click made is taken back. */
	undoPickForDoubleClick() {

		const u = this._undo;
		this._undo = null;
		if ( ! u || Date.now() - u.at > DOUBLE_CLICK_MS ) return false;
		const mode = this.session.mode;
		this.net.parse( u.text );
		Object.assign( this.session, { pending: u.pending, selected: u.selected, sequence: u.sequence } );
		this.session.mode = mode;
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

			this.session.finish();
			this.redraw();
			this.emit( 'change', 'net' );

		} catch ( e ) {

			$( 'pick-hint' ).textContent = e.message.replace( /^PickSession: /, '' ).replace( /^./, ( c ) => c.toUpperCase() ) + '.';

		}

	}

	/** Drops the pick waiting for its other end (Escape). */
	cancelPending() {

		this.session.cancelPending();
		this.redraw();

	}

	clear() {

		this.net.clear();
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

		const json = typeof text === 'string' ? JSON.parse( text ) : { ...text };
		delete json.meshes;
		this.net.fromJSON( json );
		this.gaps = null;
		// 3D points snap to the nearest vertex, as the engine does.
		for ( const f of this.net.features ) {

			if ( Array.isArray( f.a ) && this.views.a.surface ) f.a = this.views.a.surface.nearestVertex( f.a );
			if ( Array.isArray( f.b ) && this.views.b.surface ) f.b = this.views.b.surface.nearestVertex( f.b );

		}

		this.session.reset();
		this.decomposition = null;
		$( 'mode' ).querySelector( 'input[value="' + ( this.net.options.complete_net ? 'pairs' : 'single' ) + '"]' ).checked = true;
		this.session.setMode( this.net.options.complete_net ? 'pairs' : 'single' );
		this.redraw();
		this.emit( 'change', 'net' );
		this.report.info( 'Loaded ' + this.net.features.length + ' features, ' + this.net.edges().length + ' chains.', 'net' );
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

		}

		this._renderFeatureList();
		$( 'pick-hint' ).textContent = this.session.hint();
		$( 'finish' ).disabled = ! this.session.canFinish();
		this.renderGuidance();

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
